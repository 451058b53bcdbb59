// warp: backward bilinear warp of features by a flow field (grid_sample, bilinear, zeros
// padding, align_corners=True), with the flow multiplied by a fused scale s, and a validity
// mask multiplied into the output:
//   WarpMode::Pwc       (matching-pwc.md §5): mask = bilinear weight sum of an all-ones
//                       image, < 0.9999 -> 0, > 0 -> 1 (PWCDCNet.warp);
//   WarpMode::Rigidmask (segnet.md §3.2, WarpModule): mask = |gx| < 1 AND |gy| < 1 on the
//                       normalised grid (strict; zero flow zeroes the border ring).
// Both normalise with g = 2*(pixel + s*flow)/max(size-1, 1) - 1 and reproduce the float32
// round trip. features [N,C,H,W], flow [N,2,H,W] (channel 0 = u = x displacement, 1 = v),
// out [N,C,H,W]; all three may be views (channel slices). Optionally the 0/1 mask is written
// to `mask_out` [N,1,H,W] (WarpModule returns it).
#pragma once

#include <string>

#include "runtime/ops/layout.h"
#include "runtime/program.h"

namespace dytanvo::rt::ops {

enum class WarpMode { Pwc = 0, Rigidmask = 1 };

struct WarpOptions {
  float scale = 1.0f;  // s: the flow is used as flow*s (PWC: 0.625 / 1.25 / 2.5 / 5.0)
  WarpMode mode = WarpMode::Pwc;
  const Tensor* mask_out = nullptr;
  // The output in channel quads (C a multiple of 4, a whole tensor starting on a quad), for the
  // correlation's f2 (CorrelationOptions::f2_layout).
  ChannelLayout output = ChannelLayout::Planar;
};

void warp(Program& program, const std::string& name, const Tensor& features, const Tensor& flow, const Tensor& out,
          WarpOptions options = {});

}  // namespace dytanvo::rt::ops
