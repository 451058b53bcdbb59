// flow_regression: rigidmask's flow_reg (segnet.md §3.5), the truncated soft-argmax of a cost
// volume with both entropies, for each hypothesis channel k and pixel:
//   (a*, b*) = the first maximum of the (2d+1)^2 scores in flat order (u * (2d+1) + v);
//   p = softmax of the scores inside |u - a*| <= r, |v - b*| <= r (r = 3, clipped at the border);
//   flow[n, 2k] = sum p * (u - d) (+ base[n, 0]),  flow[n, 2k + 1] = sum p * (v - d) (+ base[n, 1]);
//   entropy[n, 2k] = sum -p ln clamp(p, 1e-9, 1 - 1e-9) / ln (2r+1)^2 (the window's size even
//   where clipped), entropy[n, 2k + 1] the same of the softmax of every score / ln (2d+1)^2.
// `base` is the level's up-sampled flow that every hypothesis is relative to (§3.2 step 6).
// cost a dense {N, 2d+1, 2d+1, K, H, W} volume (runtime/ops/displacement_conv.h); flow and
// entropy [N, 2K, H, W] views (e.g. the first channels of the level's hypothesis tensors).
#pragma once

#include <string>

#include "runtime/program.h"

namespace dytanvo::rt::ops {

struct FlowRegressionOptions {
  int window_radius = 3;
  const Tensor* base = nullptr;  // [N, 2, H, W] added to every hypothesis, or none
};

void flow_regression(Program& program, const std::string& name, const Tensor& cost, const Tensor& flow,
                     const Tensor& entropy, FlowRegressionOptions options = {});

}  // namespace dytanvo::rt::ops
