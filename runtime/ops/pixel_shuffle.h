// pixel_shuffle: PyTorch's PixelShuffle(r), [N, C r², H, W] -> [N, C, H r, W r]:
//   out[n][c][y][x] = x[n][c r² + (y % r) r + x % r][y / r][x / r].
// Input and output may be views (channel slices). The transposed convolutions of PWC-Net run as
// a 3x3 convolution with one output channel per (channel, phase) followed by this.
#pragma once

#include <string>

#include "runtime/program.h"

namespace dytanvo::rt::ops {

Shape pixel_shuffle_output_shape(const Shape& in, int r);
void pixel_shuffle(Program& program, const std::string& name, const Tensor& x, int r, const Tensor& out);

}  // namespace dytanvo::rt::ops
