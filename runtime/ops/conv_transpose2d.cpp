#include "runtime/ops/conv_transpose2d.h"

#include <algorithm>

#include "runtime/error.h"
#include "runtime/ops/checks.h"

namespace dytanvo::rt::ops {
namespace {

constexpr uint32_t kLocalSize = 64;

uint32_t pack2(int lo, int hi) { return uint32_t(lo) | (uint32_t(hi) << 16); }

int block_for(int cout) {
  if (cout <= 1) return 1;
  if (cout <= 2) return 2;
  if (cout <= 4) return 4;
  return 8;
}

// Weight slots per (tap, input channel): the block's lanes rounded up to whole RGBA texels.
int lane_slots(int block) { return std::max(block, 4); }

}  // namespace

ConvTranspose2dWeights conv_transpose2d_weights(Program& program, const std::string& name, std::span<const float> weight,
                                                std::span<const float> bias, int cin, int cout,
                                                ConvTranspose2dGeometry g) {
  if (cin <= 0 || cout <= 0) throw RuntimeError(name + ": cin and cout must be positive");
  if (g.kh <= 0 || g.kw <= 0 || g.stride_h <= 0 || g.stride_w <= 0 || g.pad_h < 0 || g.pad_w < 0 || g.kh > 0xffff ||
      g.kw > 0xffff || g.stride_h > 0xffff || g.stride_w > 0xffff || g.pad_h > 0xffff || g.pad_w > 0xffff)
    throw RuntimeError(name + ": invalid kernel size, stride or padding");
  if (g.out_pad_h < 0 || g.out_pad_w < 0 || g.out_pad_h >= g.stride_h || g.out_pad_w >= g.stride_w)
    throw RuntimeError(name + ": output_padding must be in [0, stride)");
  const size_t taps = size_t(g.kh) * g.kw;
  expect_size(name + ".weight", weight.size(), size_t(cin) * cout * taps);
  if (!bias.empty()) expect_size(name + ".bias", bias.size(), size_t(cout));

  const int ob = block_for(cout), slots = lane_slots(ob);
  const int blocks = (cout + ob - 1) / ob;
  std::vector<float> packed(size_t(blocks) * taps * cin * slots, 0.0f);
  for (int ci = 0; ci < cin; ++ci)
    for (int co = 0; co < cout; ++co)
      for (size_t k = 0; k < taps; ++k)
        packed[((size_t(co / ob) * taps + k) * cin + ci) * slots + co % ob] = weight[(size_t(ci) * cout + co) * taps + k];
  ConvTranspose2dWeights w;
  w.packed = program.flat_constant(name + ".weight", std::move(packed));
  w.bias = bias_constant(program, name, bias);
  w.cout = cout;
  w.cin = cin;
  w.block = ob;
  w.geometry = g;
  return w;
}

Shape conv_transpose2d_output_shape(const Shape& in, const ConvTranspose2dWeights& w) {
  const auto& g = w.geometry;
  const int oh = (in.h - 1) * g.stride_h - 2 * g.pad_h + g.kh + g.out_pad_h;
  const int ow = (in.w - 1) * g.stride_w - 2 * g.pad_w + g.kw + g.out_pad_w;
  return {in.n, w.cout, oh, ow};
}

double conv_transpose2d_macs(const Shape& in, const ConvTranspose2dWeights& w) {
  return double(in.n) * in.h * in.w * w.cin * w.cout * w.geometry.kh * w.geometry.kw;
}

void conv_transpose2d(Program& program, const std::string& name, const Tensor& x, const ConvTranspose2dWeights& w,
                      const Tensor& out, Epilogue epilogue) {
  const auto& g = w.geometry;
  expect_channels(name, "input", x, w.cin);
  const Shape want = conv_transpose2d_output_shape(x.shape(), w);
  if (want.h <= 0 || want.w <= 0)
    throw RuntimeError(name + ": input " + x.shape().str() + " gives an empty output (padding too large)");
  expect_shape(name, "output", out, want);

  Dispatch d;
  d.name = name;
  d.shader = "conv_transpose2d";
  d.local_size = {kLocalSize, 1, 1};
  // Phase pixels per invocation: as many as keep TX * block accumulators at 16.
  const int tx = std::min(8, std::max(1, 16 / w.block));
  const int ntx = (g.kw + g.stride_w - 1) / g.stride_w;
  d.constants = {uint32_t(w.block), uint32_t(tx), uint32_t(ntx), w.bias ? 1u : 0u, uint32_t(epilogue.act)};
  d.bindings = {{out, true}, {x, false, true}, {w.packed, false, true, 4}, {w.bias ? *w.bias : w.packed, false}};
  d.push = {uint32_t(w.cin), uint32_t(x.h()), uint32_t(x.w()),
            uint32_t(w.cout), uint32_t(want.h), uint32_t(want.w),
            uint32_t(g.kh), uint32_t(g.kw),
            pack2(g.stride_h, g.stride_w), pack2(g.pad_h, g.pad_w),
            uint32_t(x.batch_stride()), uint32_t(out.batch_stride()),
            f32_bits(epilogue.slope)};
  // The largest phase (0, 0) has ceil(OH/sh) rows of ceil(OW/sw) pixels, in tiles of tx.
  const uint64_t phase_w = uint64_t((want.w + g.stride_w - 1) / g.stride_w);
  const uint64_t invocations = uint64_t((want.h + g.stride_h - 1) / g.stride_h) * ((phase_w + tx - 1) / tx);
  d.groups = {uint32_t((invocations + kLocalSize - 1) / kLocalSize), uint32_t((w.cout + w.block - 1) / w.block),
              uint32_t(x.n() * g.stride_h * g.stride_w)};
  program.add(std::move(d));
}

}  // namespace dytanvo::rt::ops
