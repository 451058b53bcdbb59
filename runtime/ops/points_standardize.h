// points_standardize: SegNet's normalisation of its pseudo 3-D points (spec/segnet.md §6.6 step
// 3). `x` [1, 6, h, w] holds two point sets (rows X0.x, X0.y, X0.z, X1.x, X1.y, X1.z); each
// coordinate is centred on its mean over both sets (2 h w values), then every value divided by
// the unbiased standard deviation of all 6 h w centred values. One workgroup.
#pragma once

#include <string>

#include "runtime/program.h"

namespace dytanvo::rt::ops {

// `out` [1, 6, h, w] (may be a channel view of the head input).
void points_standardize(Program& program, const std::string& name, const Tensor& x, const Tensor& out);

}  // namespace dytanvo::rt::ops
