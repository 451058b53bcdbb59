#include "runtime/ops/lower_median.h"

#include "runtime/error.h"

namespace dytanvo::rt::ops {

void lower_median(Program& program, const std::string& name, const Tensor& x, const Tensor& out) {
  if (!x.contiguous()) throw RuntimeError(name + ": input '" + x.name() + "' must be dense");
  const uint64_t count = x.extent();
  if (count == 0 || count >= (uint64_t(1) << 31)) throw RuntimeError(name + ": input '" + x.name() + "' is empty or too large");
  if (out.extent() != 1) throw RuntimeError(name + ": output '" + out.name() + "' must be one element");
  Dispatch d;
  d.name = name;
  d.shader = "lower_median";
  d.local_size = {256, 1, 1};
  d.bindings = {{out, true}, {x, false}};
  d.push = {uint32_t(count)};
  d.groups = {1, 1, 1};
  program.add(std::move(d));
}

}  // namespace dytanvo::rt::ops
