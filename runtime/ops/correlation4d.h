// correlation4d: the rigidmask 4-D cost volume (segnet.md §3.2 step 3) fused with the 1x1x1
// projection that consumes it (butterfly4D's projfeat4d + BatchNorm + ReLU, §3.3 step 1), so the
// C-channel volume (573 MB at the finest level of a 576x768 input) is never stored:
//   out[n, u, v, o, y, x] = act(sum_c W[o, c] * LReLU(f1[n,c,y,x] * f2[n,c,y+v-d,x+u-d]) + bias[o])
// u the horizontal and v the vertical offset, each 0..2d; where the f2 pixel is outside the map
// the product is 0 (the reference's volume starts zeroed). The LeakyReLU slope is 0.1.
// f1, f2 [N, C, H, W] views; out a dense {N, 2d+1, 2d+1, Cout, H, W} cost volume in the
// displacement-major layout of runtime/ops/displacement_conv.h.
#pragma once

#include <optional>
#include <span>
#include <string>

#include "runtime/ops/activation.h"
#include "runtime/program.h"

namespace dytanvo::rt::ops {

// The projection packed for the kernel: [c][Cout] then the bias (zeros without one).
struct Correlation4dWeights {
  Tensor packed;
  int cout = 0, cin = 0;
};

// `weight` [Cout, C] (a Conv3d 1x1x1 weight), `bias` [Cout] or empty; Cout a multiple of 4, at most 32.
Correlation4dWeights correlation4d_weights(Program& program, const std::string& name, std::span<const float> weight,
                                           std::span<const float> bias, int cout, int cin);

struct Correlation4dOptions {
  int max_displacement = 4;
  float cost_slope = 0.1f;
  Epilogue epilogue = {Activation::ReLU, 0.1f};
};

Dims correlation4d_output_dims(const Shape& f1, int cout, int max_displacement = 4);

void correlation4d(Program& program, const std::string& name, const Tensor& f1, const Tensor& f2,
                   const Correlation4dWeights& w, const Tensor& out, Correlation4dOptions options = {});

}  // namespace dytanvo::rt::ops
