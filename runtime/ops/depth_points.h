// depth_points: SegNet's depth contrast and pseudo 3-D points (spec/segnet.md §6.5 steps 5-6, §6.6
// steps 1-2) on rigidity_costs' grid, given the lower medians of disp, |P3| and 1 / disp:
//   log_ratio = 3 ln((med_disp / med_p3dmag) |P3| / disp)        (as the head takes it)
//   depth = clamp(1 / disp, med_depth / 10, med_depth * 10)
//   X0 = depth Kinv p0,  X1 = R ((depth / tau) Kinv_n p1)        (rotation removed)
#pragma once

#include <string>

#include "runtime/program.h"

namespace dytanvo::rt::ops {

// `points` [1, 8, h, w] from rigidity_costs; `medians` [1, 3, 1, 1] (disp, p3dmag, depth);
// `geometry` as rigidity_costs; `log_ratio` [1, 1, h, w]; `xs` [1, 6, h, w] (X0, then X1).
void depth_points(Program& program, const std::string& name, const Tensor& points, const Tensor& medians,
                  const Tensor& geometry, const Tensor& log_ratio, const Tensor& xs);

}  // namespace dytanvo::rt::ops
