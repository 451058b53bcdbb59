// displacement_conv: the convolutions of rigidmask's separable 4-D filters (segnet.md §3.3) that
// run over the displacement plane, per pixel: a Conv3d with kernel (k, k, 1), stride (s, s, 1),
// padding (k/2, k/2, 0) on the (u, v, h*w) view (sepConv4d's `conv2`, k = 3; projfeat4d and the
// full-mode downsample, k = 1), with fused bias (BatchNorm folded) and activation:
//   out[n, u', v', o, y, x] = act(sum_{a, b, c} W[o, c, a, b] * x[n, s*u'+a-k/2, s*v'+b-k/2, c, y, x] + bias[o])
//
// Cost volumes are dense rank-6 tensors {N, U, V, C, H, W}, displacement-major (the reference
// holds (N, C, U, V, H, W)): u the horizontal and v the vertical offset. Each displacement's
// [C, H, W] block is then an NCHW image, so the filters' spatial convolutions (kernel (1, k, k) on
// the (u*v, h, w) view, sepConv4d's `conv1`) are plain conv2d over a batch of N*U*V images, and
// the displacement-plane convolution here reads whole [C, pixel] blocks.
#pragma once

#include <span>
#include <string>

#include "runtime/ops/activation.h"
#include "runtime/program.h"

namespace dytanvo::rt::ops {

// Packed for the kernel: [a][b][c][Cout] then the bias (zeros without one).
struct DisplacementConvWeights {
  Tensor packed;
  int cout = 0, cin = 0, kernel = 3, stride = 1;
};

// `weight` [Cout, C, k, k] (a Conv3d weight [Cout, C, k, k, 1]), `bias` [Cout] or empty; k odd,
// Cout a multiple of 4 up to 32, stride 1 or 2.
DisplacementConvWeights displacement_conv_weights(Program& program, const std::string& name,
                                                  std::span<const float> weight, std::span<const float> bias, int cout,
                                                  int cin, int kernel, int stride);

// {N, U', V', Cout, H, W} with U' = (U - 1) / s + 1 (padding k/2).
Dims displacement_conv_output_dims(const Dims& input, const DisplacementConvWeights& w);

// x and out dense cost volumes (as above).
void displacement_conv(Program& program, const std::string& name, const Tensor& x, const DisplacementConvWeights& w,
                       const Tensor& out, Epilogue epilogue = {});

}  // namespace dytanvo::rt::ops
