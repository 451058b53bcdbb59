#include "runtime/ops/l2_normalize.h"

#include "runtime/error.h"
#include "runtime/ops/checks.h"

namespace dytanvo::rt::ops {
namespace {
constexpr uint32_t kLocalSize = 64;
}  // namespace

void l2_normalize(Program& program, const std::string& name, const Tensor& x, const Tensor& out, float eps) {
  expect_shape(name, "output", out, x.shape());
  const uint64_t plane = uint64_t(x.shape().plane());
  if (plane == 0 || x.c() == 0) throw RuntimeError(name + ": input '" + x.name() + "' is empty");
  Dispatch d;
  d.name = name;
  d.shader = "l2_normalize";
  d.local_size = {kLocalSize, 1, 1};
  d.bindings = {{out, true}, {x, false, true}};
  d.push = {uint32_t(x.c()), uint32_t(plane), uint32_t(out.batch_stride()), uint32_t(x.batch_stride()), f32_bits(eps)};
  d.groups = {uint32_t((plane + kLocalSize - 1) / kLocalSize), 1, uint32_t(x.n())};
  program.add(std::move(d));
}

}  // namespace dytanvo::rt::ops
