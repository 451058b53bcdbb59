#include "runtime/ops/pixel_shuffle.h"

#include "runtime/error.h"
#include "runtime/ops/checks.h"

namespace dytanvo::rt::ops {
namespace {
constexpr uint32_t kLocalSize = 64;
}  // namespace

Shape pixel_shuffle_output_shape(const Shape& in, int r) { return {in.n, in.c / (r * r), in.h * r, in.w * r}; }

void pixel_shuffle(Program& program, const std::string& name, const Tensor& x, int r, const Tensor& out) {
  if (r < 1 || r > 16) throw RuntimeError(name + ": upscale factor " + std::to_string(r) + " must be 1 to 16");
  if (x.c() % (r * r) != 0)
    throw RuntimeError(name + ": input " + x.shape().str() + " has a channel count that is not a multiple of " +
                       std::to_string(r * r));
  expect_shape(name, "output", out, pixel_shuffle_output_shape(x.shape(), r));
  Dispatch d;
  d.name = name;
  d.shader = "pixel_shuffle";
  d.local_size = {kLocalSize, 1, 1};
  d.bindings = {{out, true}, {x, false, true}};
  d.push = {uint32_t(x.h()), uint32_t(x.w()), uint32_t(r), uint32_t(out.batch_stride()), uint32_t(x.batch_stride())};
  const uint64_t pixels = uint64_t(out.h()) * out.w();
  d.groups = {uint32_t((pixels + kLocalSize - 1) / kLocalSize), uint32_t(out.c()), uint32_t(x.n())};
  program.add(std::move(d));
}

}  // namespace dytanvo::rt::ops
