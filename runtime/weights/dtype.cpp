#include "runtime/weights/dtype.h"

#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <utility>

namespace dytanvo::weights {
namespace {
struct DTypeRow {
  DType type;
  std::string_view name;
  size_t size;
};
constexpr std::array<DTypeRow, 10> kDTypes{{{DType::F32, "F32", 4},
                                            {DType::F16, "F16", 2},
                                            {DType::BF16, "BF16", 2},
                                            {DType::F64, "F64", 8},
                                            {DType::I64, "I64", 8},
                                            {DType::I32, "I32", 4},
                                            {DType::I16, "I16", 2},
                                            {DType::I8, "I8", 1},
                                            {DType::U8, "U8", 1},
                                            {DType::BOOL, "BOOL", 1}}};
const DTypeRow& row(DType t) {
  for (const auto& r : kDTypes)
    if (r.type == t) return r;
  throw WeightError("unknown dtype");
}

// Reads one little-endian element; memcpy keeps unaligned sources well-defined.
template <typename T>
T load_le(const std::byte* p) {
  static_assert(std::endian::native == std::endian::little, "big-endian hosts are not supported");
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

float element_to_float(DType t, const std::byte* p) {
  switch (t) {
    case DType::F32: return load_le<float>(p);
    case DType::F16: return half_to_float(load_le<uint16_t>(p));
    case DType::BF16: return bfloat16_to_float(load_le<uint16_t>(p));
    case DType::F64: return static_cast<float>(load_le<double>(p));
    case DType::I64: return static_cast<float>(load_le<int64_t>(p));
    case DType::I32: return static_cast<float>(load_le<int32_t>(p));
    case DType::I16: return static_cast<float>(load_le<int16_t>(p));
    case DType::I8: return static_cast<float>(load_le<int8_t>(p));
    case DType::U8: return static_cast<float>(load_le<uint8_t>(p));
    case DType::BOOL: return load_le<uint8_t>(p) != 0 ? 1.0f : 0.0f;
  }
  return 0.0f;
}
}  // namespace

size_t dtype_size(DType t) { return row(t).size; }
std::string_view dtype_name(DType t) { return row(t).name; }
bool parse_dtype_name(std::string_view name, DType& out) {
  for (const auto& r : kDTypes)
    if (r.name == name) {
      out = r.type;
      return true;
    }
  return false;
}
bool is_floating(DType t) { return t == DType::F32 || t == DType::F16 || t == DType::BF16 || t == DType::F64; }

float half_to_float(uint16_t h) {
  const uint32_t sign = static_cast<uint32_t>(h & 0x8000u) << 16;
  const uint32_t exponent = (h >> 10) & 0x1fu;
  uint32_t mantissa = h & 0x3ffu;
  uint32_t bits;
  if (exponent == 0x1f) {
    bits = sign | 0x7f800000u | (mantissa << 13);  // Inf / NaN (payload kept)
  } else if (exponent != 0) {
    bits = sign | ((exponent + 112u) << 23) | (mantissa << 13);
  } else if (mantissa == 0) {
    bits = sign;  // signed zero
  } else {
    // Subnormal half: shift the mantissa up until its leading one becomes the implicit bit.
    uint32_t e = 113;
    while ((mantissa & 0x400u) == 0) {
      mantissa <<= 1;
      --e;
    }
    bits = sign | (e << 23) | ((mantissa & 0x3ffu) << 13);
  }
  return std::bit_cast<float>(bits);
}

float bfloat16_to_float(uint16_t b) { return std::bit_cast<float>(static_cast<uint32_t>(b) << 16); }

void convert_to_f32(DType t, std::span<const std::byte> src, std::span<float> dst) {
  const size_t size = dtype_size(t);
  if (src.size() / size != dst.size() || src.size() % size != 0)
    throw WeightError("convert_to_f32: source holds " + std::to_string(src.size()) + " bytes, expected " +
                      std::to_string(dst.size()) + " elements of " + std::string(dtype_name(t)));
  if (t == DType::F32) {
    if (!src.empty()) std::memcpy(dst.data(), src.data(), src.size());
    return;
  }
  for (size_t i = 0; i < dst.size(); ++i) dst[i] = element_to_float(t, src.data() + i * size);
}

}  // namespace dytanvo::weights
