// correlation: the PWC-Net cost volume (matching-pwc.md §4), kernel 1, stride 1, maximum
// displacement d (PWC: 4), output (2d+1)^2 channels in the order c = (dy+d)(2d+1) + (dx+d)
// (dx fastest), mean over the C channels, f2 zero outside the map, optional fused activation
// (PWC applies LeakyReLU 0.1). f1, f2 [N,C,H,W] and out [N,(2d+1)^2,H,W] may be views; the
// decoder writes straight into channels 0..80 of the level-input concatenation. f2 may come in
// channel quads (the decoder's warped features): its window is then one RGBA fetch per pixel and
// 4 channels, and the sums are carried once per 4 channels (lavapipe writes every loop-carried
// value back through a masked blend), about half the stage's time.
#pragma once

#include <string>

#include "runtime/ops/activation.h"
#include "runtime/ops/layout.h"
#include "runtime/program.h"

namespace dytanvo::rt::ops {

struct CorrelationOptions {
  int max_displacement = 4;
  Epilogue epilogue = {Activation::LeakyReLU, 0.1f};
  // f2 in channel quads (C a multiple of 4), as `warp` writes it with WarpOptions::output.
  ChannelLayout f2_layout = ChannelLayout::Planar;
};

Shape correlation_output_shape(const Shape& f1, int max_displacement = 4);

void correlation(Program& program, const std::string& name, const Tensor& f1, const Tensor& f2, const Tensor& out,
                 CorrelationOptions options = {});

}  // namespace dytanvo::rt::ops
