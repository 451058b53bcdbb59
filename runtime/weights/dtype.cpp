#include "runtime/weights/dtype.h"

#include <array>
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

}  // namespace dytanvo::weights
