#pragma once

#include <cstddef>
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

}  // namespace dytanvo::weights
