// conv2d: any kernel size, stride, padding, dilation, groups; optional bias; fused activation
// and residual add; output into any view (e.g. a channel slice of a concatenation).
#pragma once

#include <optional>
#include <span>
#include <string>

#include "runtime/ops/activation.h"
#include "runtime/ops/layout.h"
#include "runtime/program.h"

namespace dytanvo::rt::ops {

struct Conv2dGeometry {
  int kh = 3, kw = 3;
  int stride_h = 1, stride_w = 1;
  int pad_h = 0, pad_w = 0;
  int dil_h = 1, dil_w = 1;
  int groups = 1;
  static Conv2dGeometry square(int k, int stride = 1, int pad = 0, int dilation = 1, int groups = 1) {
    return {k, k, stride, stride, pad, pad, dilation, dilation, groups};
  }
};

// Weights packed for the kernel: PyTorch layout [cout, cin/groups, kh, kw] in, blocks of 8
// output channels with the 8 values of each tap adjacent out.
struct Conv2dWeights {
  Tensor packed;
  std::optional<Tensor> bias;
  int cout = 0, cin = 0;  // cin = total input channels
  Conv2dGeometry geometry;
};

// Whether `program`'s shaders store channel quads as pairs of 64-bit words (the _wide variants,
// rt::Tuning::wide_stores; fp32 programs only).
bool wide_stores(const Program& program);

Conv2dWeights conv2d_weights(Program& program, const std::string& name, std::span<const float> weight,
                             std::span<const float> bias, int cout, int cin, Conv2dGeometry geometry);

Shape conv2d_output_shape(const Shape& input, const Conv2dWeights& w);

// Where conv2d's input and output are, beyond plain NCHW. Channel-quad input needs no padding
// and input channels per group in multiples of 4; channel-quad output (and residual) needs output
// channels per group in multiples of 4.
struct Conv2dLayout {
  ChannelLayout input = ChannelLayout::Planar;
  // Channels from one group's first input channel to the next's, when the groups' inputs are
  // not adjacent (0: cin / groups, adjacent); x then spans from the first group's first channel
  // to the last group's last, (groups - 1) * group_stride + cin / groups channels. The Winograd
  // GEMMs use it to read a suffix of each position's channels of a shared transform.
  int group_stride = 0;
  ChannelLayout output = ChannelLayout::Planar;  // also the residual's
  // Groups whose channel-quad inputs are interleaved texel by texel in sets of `interleave` (1, 2
  // or 4; a pointwise convolution with channel-quad input and groups a multiple of it):
  // x[g / G][c / 4][pixel][g % G][4], a Winograd transform's positions. x then spans
  // (groups - G) * group_stride + G * cin / groups channels of planes. A channel-quad output (and
  // residual) is interleaved alike, out[g / G][co / 4][pixel][g % G][4]; a planar one is not.
  int interleave = 1;
};

// out = act(conv(x) + bias + residual). `out` must have conv2d_output_shape(x) and may be a view.
void conv2d(Program& program, const std::string& name, const Tensor& x, const Conv2dWeights& w, const Tensor& out,
            Epilogue epilogue = {}, const Tensor* residual = nullptr, const Conv2dLayout& layout = {});

// Output pixels that conv2d's workgroups cover for a map of `output_pixels` on this device, whole
// workgroups: what its lanes compute, the idle lanes of the last workgroup included (before the
// finer split of dispatches too small to occupy a CPU driver's threads).
uint64_t conv2d_lane_pixels(const Context& ctx, uint64_t output_pixels);

// Multiply-accumulates of one conv2d call, for GFLOP/s reports.
double conv2d_macs(const Shape& input, const Conv2dWeights& w);

}  // namespace dytanvo::rt::ops
