#include "runtime/ops/points_standardize.h"

#include "runtime/error.h"
#include "runtime/ops/checks.h"

namespace dytanvo::rt::ops {

void points_standardize(Program& program, const std::string& name, const Tensor& x, const Tensor& out) {
  expect_shape(name, "input", x, {1, 6, x.h(), x.w()});
  expect_shape(name, "output", out, x.shape());
  const uint64_t n = uint64_t(x.h()) * x.w();
  if (n == 0 || 6 * n >= (uint64_t(1) << 24))  // the counts divide as floats
    throw RuntimeError(name + ": input '" + x.name() + "' " + x.shape().str() + " is empty or too large");
  Dispatch d;
  d.name = name;
  d.shader = "points_standardize";
  d.local_size = {256, 1, 1};
  d.bindings = {{out, true}, {x, false}};
  d.push = {uint32_t(n)};
  d.groups = {1, 1, 1};
  program.add(std::move(d));
}

}  // namespace dytanvo::rt::ops
