#pragma once

#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>

namespace dytanvo::weights {

// Every failure to read or validate a weight file: the message names the file and the problem.
class WeightError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class DType { F32, F16, BF16, F64, I64, I32, I16, I8, U8, BOOL };

size_t dtype_size(DType t);
std::string_view dtype_name(DType t);  // safetensors spelling: "F32", "I64", ...
bool parse_dtype_name(std::string_view name, DType& out);
bool is_floating(DType t);

float half_to_float(uint16_t bits);
float bfloat16_to_float(uint16_t bits);

// Converts `dst.size()` little-endian elements of type `t` from `src` to float32.
// `src` must hold exactly dst.size() * dtype_size(t) bytes (checked).
void convert_to_f32(DType t, std::span<const std::byte> src, std::span<float> dst);

}  // namespace dytanvo::weights
