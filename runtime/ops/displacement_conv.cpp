#include "runtime/ops/displacement_conv.h"

#include "runtime/error.h"
#include "runtime/ops/checks.h"
#include "runtime/ops/variants.h"

namespace dytanvo::rt::ops {
namespace {

constexpr uint32_t kLocalSize = 64;
constexpr int kPixelsPerInvocation = 4;
constexpr int kMaxOutputs = 32;

}  // namespace

DisplacementConvWeights displacement_conv_weights(Program& program, const std::string& name,
                                                  std::span<const float> weight, std::span<const float> bias, int cout,
                                                  int cin, int k, int stride) {
  if (cout <= 0 || cout % 4 != 0 || cout > kMaxOutputs || cin <= 0)
    throw RuntimeError(name + ": " + std::to_string(cout) + " output channels; the displacement convolution takes a multiple of 4 up to " +
                       std::to_string(kMaxOutputs));
  if (k <= 0 || k % 2 == 0 || k > 7 || stride < 1 || stride > 2)
    throw RuntimeError(name + ": kernel " + std::to_string(k) + ", stride " + std::to_string(stride) +
                       "; expected an odd kernel up to 7 and stride 1 or 2");
  expect_size(name + ".weight", weight.size(), size_t(cout) * cin * k * k);
  if (!bias.empty()) expect_size(name + ".bias", bias.size(), size_t(cout));
  const size_t taps = size_t(k) * k;
  std::vector<float> packed((taps * cin + 1) * cout, 0.0f);
  for (int o = 0; o < cout; ++o) {
    for (int c = 0; c < cin; ++c)
      for (size_t t = 0; t < taps; ++t) packed[(t * cin + c) * cout + o] = weight[(size_t(o) * cin + c) * taps + t];
    if (!bias.empty()) packed[taps * cin * cout + o] = bias[o];
  }
  DisplacementConvWeights w;
  w.packed = program.flat_constant(name + ".weight", std::move(packed));
  w.cout = cout;
  w.cin = cin;
  w.kernel = k;
  w.stride = stride;
  return w;
}

Dims displacement_conv_output_dims(const Dims& in, const DisplacementConvWeights& w) {
  const int pad = w.kernel / 2;
  auto out_extent = [&](int64_t n) { return (n + 2 * pad - w.kernel) / w.stride + 1; };
  return {in[0], out_extent(in[1]), out_extent(in[2]), w.cout, in[4], in[5]};
}

void displacement_conv(Program& program, const std::string& name, const Tensor& x, const DisplacementConvWeights& w,
                       const Tensor& out, Epilogue epilogue) {
  expect_cost_volume(name, "input", x);
  expect_cost_volume(name, "output", out);
  const Dims& in = x.dims();
  if (in[3] != w.cin)
    throw RuntimeError(name + ": input '" + x.name() + "' " + in.str() + " has " + std::to_string(in[3]) +
                       " channels, expected " + std::to_string(w.cin));
  const Dims od = displacement_conv_output_dims(in, w);
  expect_dims(name, "output", out, od);
  const uint64_t plane = uint64_t(in[4]) * in[5];
  if (plane == 0 || in[1] == 0 || in[2] == 0) throw RuntimeError(name + ": input '" + x.name() + "' is empty");
  if (x.extent() >= (uint64_t(1) << 32) || out.extent() >= (uint64_t(1) << 32))
    throw RuntimeError(name + ": cost volume '" + x.name() + "' is too large");

  const bool rows = plane % 4 == 0 && x.offset_in_slot() % 4 == 0 && out.offset_in_slot() % 4 == 0;
  Dispatch d;
  d.name = name;
  d.shader = rows ? with_wide_stores(program, "displacement_conv") : "displacement_conv";
  d.local_size = {kLocalSize, 1, 1};
  d.constants = {uint32_t(w.kernel), uint32_t(w.cout), rows ? 1u : 0u, uint32_t(epilogue.act), uint32_t(w.cin)};
  d.bindings = {{out, true}, {x, false, true, rows ? 4 : 1}, {w.packed, false, true, 4}};
  d.push = {uint32_t(in[1]), uint32_t(in[2]), uint32_t(od[1]), uint32_t(od[2]), uint32_t(plane),
            uint32_t(w.stride), uint32_t(w.kernel / 2), uint32_t(out.stride(0)), uint32_t(x.stride(0)),
            f32_bits(epilogue.slope)};
  const uint64_t invocations = (plane + kPixelsPerInvocation - 1) / kPixelsPerInvocation;
  // Displacements in x, the fastest (see displacement_conv.comp).
  d.groups = {uint32_t(od[1] * od[2]),
              grid_groups(invocations, kLocalSize, name + ": cost volume '" + x.name() + "' has too many pixels per displacement"),
              uint32_t(in[0])};
  program.add(std::move(d));
}

}  // namespace dytanvo::rt::ops
