#include "runtime/ops/correlation4d.h"

#include "runtime/error.h"
#include "runtime/ops/checks.h"
#include "runtime/ops/variants.h"

namespace dytanvo::rt::ops {
namespace {

constexpr uint32_t kLocalSize = 64;
constexpr int kPixelsPerInvocation = 4;
constexpr int kMaxOutputs = 32;

bool whole_texels(const Tensor& t) { return t.offset_in_slot() % 4 == 0 && t.batch_stride() % 4 == 0; }

}  // namespace

Correlation4dWeights correlation4d_weights(Program& program, const std::string& name, std::span<const float> weight,
                                           std::span<const float> bias, int cout, int cin) {
  if (cout <= 0 || cout % 4 != 0 || cout > kMaxOutputs || cin <= 0)
    throw RuntimeError(name + ": " + std::to_string(cout) + " output channels; the 4-D correlation takes a multiple of 4 up to " +
                       std::to_string(kMaxOutputs));
  expect_size(name + ".weight", weight.size(), size_t(cout) * cin);
  if (!bias.empty()) expect_size(name + ".bias", bias.size(), size_t(cout));
  std::vector<float> packed(size_t(cin + 1) * cout, 0.0f);
  for (int o = 0; o < cout; ++o) {
    for (int c = 0; c < cin; ++c) packed[size_t(c) * cout + o] = weight[size_t(o) * cin + c];
    if (!bias.empty()) packed[size_t(cin) * cout + o] = bias[o];
  }
  return {program.flat_constant(name + ".weight", std::move(packed)), cout, cin};
}

Dims correlation4d_output_dims(const Shape& f1, int cout, int d) {
  const int k = 2 * d + 1;
  return {f1.n, k, k, cout, f1.h, f1.w};
}

void correlation4d(Program& program, const std::string& name, const Tensor& f1, const Tensor& f2,
                   const Correlation4dWeights& w, const Tensor& out, Correlation4dOptions o) {
  const int d = o.max_displacement;
  if (d < 0 || d > 8) throw RuntimeError(name + ": max displacement " + std::to_string(d) + " is outside [0, 8]");
  if (f1.shape().numel() == 0) throw RuntimeError(name + ": f1 '" + f1.name() + "' is empty");
  expect_shape(name, "f2", f2, f1.shape());
  expect_channels(name, "f1", f1, w.cin);
  expect_cost_volume(name, "output", out);
  expect_dims(name, "output", out, correlation4d_output_dims(f1.shape(), w.cout, d));

  const int W = f1.w();
  const uint32_t tiles = uint32_t((W + kPixelsPerInvocation - 1) / kPixelsPerInvocation);
  const bool rows = W % 4 == 0;
  const bool a_rows = rows && whole_texels(f1), y_rows = rows && out.offset_in_slot() % 4 == 0;
  Dispatch disp;
  disp.name = name;
  disp.shader = y_rows ? with_wide_stores(program, "correlation4d") : "correlation4d";
  disp.local_size = {kLocalSize, 1, 1};
  disp.constants = {uint32_t(d), uint32_t(w.cout), a_rows ? 1u : 0u, y_rows ? 1u : 0u, uint32_t(o.epilogue.act)};
  disp.bindings = {{out, true}, {f1, false, true, a_rows ? 4 : 1}, {f2, false, true}, {w.packed, false, true, 4}};
  disp.push = {uint32_t(f1.c()), uint32_t(f1.h()), uint32_t(W), tiles, uint32_t(out.stride(0)),
               uint32_t(f1.batch_stride()), uint32_t(f2.batch_stride()), f32_bits(o.cost_slope), f32_bits(o.epilogue.slope)};
  const uint64_t invocations = uint64_t(f1.h()) * tiles;
  // Displacements in x, the fastest (see correlation4d.comp).
  disp.groups = {uint32_t((2 * d + 1) * (2 * d + 1)),
                 grid_groups(invocations, kLocalSize, name + ": f1 '" + f1.name() + "' has too many pixels"),
                 uint32_t(f1.n())};
  program.add(std::move(disp));
}

}  // namespace dytanvo::rt::ops
