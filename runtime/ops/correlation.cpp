#include "runtime/ops/correlation.h"

#include "runtime/error.h"
#include "runtime/ops/checks.h"
#include "runtime/ops/variants.h"

namespace dytanvo::rt::ops {
namespace {

constexpr uint32_t kLocalSize = 64;
constexpr int kPixelsPerInvocation = 4;

}  // namespace

Shape correlation_output_shape(const Shape& f1, int d) {
  const int k = 2 * d + 1;
  return {f1.n, k * k, f1.h, f1.w};
}

void correlation(Program& program, const std::string& name, const Tensor& f1, const Tensor& f2, const Tensor& out,
                 CorrelationOptions o) {
  const int d = o.max_displacement;
  if (d < 0 || d > 8) throw RuntimeError(name + ": max displacement " + std::to_string(d) + " is outside [0, 8]");
  if (f1.shape().numel() == 0) throw RuntimeError(name + ": f1 '" + f1.name() + "' is empty");
  expect_shape(name, "f2", f2, f1.shape());
  expect_shape(name, "output", out, correlation_output_shape(f1.shape(), d));

  const uint32_t tiles = uint32_t((f1.w() + kPixelsPerInvocation - 1) / kPixelsPerInvocation);
  Dispatch disp;
  disp.name = name;
  disp.local_size = {kLocalSize, 1, 1};
  const bool quads = o.f2_layout == ChannelLayout::ChannelQuads;
  if (quads && (f1.c() % 4 != 0 || f2.offset_in_slot() % 4 != 0 || f2.batch_stride() % 4 != 0 || !f2.contiguous()))
    throw RuntimeError(name + ": f2 '" + f2.name() + "' in channel quads needs a multiple of 4 channels (not " +
                       std::to_string(f1.c()) + ") and a whole tensor starting on a quad");
  // Rows of whole texels (the shader's A_ROWS and Y_ROWS): every invocation's pixels inside the
  // row, every channel plane and batch on a texel boundary.
  auto whole_texels = [](const Tensor& t) {
    return t.offset_in_slot() % 4 == 0 && t.batch_stride() % 4 == 0 && (uint64_t(t.h()) * t.w()) % 4 == 0;
  };
  const bool rows = kPixelsPerInvocation == 4 && f1.w() % 4 == 0;
  const bool a_rows = rows && whole_texels(f1), y_rows = rows && whole_texels(out);
  disp.shader = y_rows ? with_wide_stores(program, "correlation") : "correlation";
  disp.constants = {uint32_t(d), uint32_t(kPixelsPerInvocation), quads ? 1u : 0u, a_rows ? 1u : 0u, y_rows ? 1u : 0u,
                    uint32_t(o.epilogue.act)};
  disp.bindings = {{out, true}, {f1, false, true, a_rows ? 4 : 1}, {f2, false, true, quads ? 4 : 1}};
  disp.push = {uint32_t(f1.c()), uint32_t(f1.h()), uint32_t(f1.w()), tiles,
               uint32_t(out.batch_stride()), uint32_t(f1.batch_stride()), uint32_t(f2.batch_stride()),
               f32_bits(o.epilogue.slope)};
  const uint64_t invocations = uint64_t(f1.h()) * tiles;
  disp.groups = {uint32_t((invocations + kLocalSize - 1) / kLocalSize), uint32_t(2 * d + 1), uint32_t(f1.n())};
  program.add(std::move(disp));
}

}  // namespace dytanvo::rt::ops
