// l2_normalize: out = x / (||x||_2 + eps), the norm over the channels of each pixel (rigidmask's
// feature normalisation before the 4-D correlation, segnet.md §3.2 step 1: eps = 1e-9).
// x and out [N, C, H, W] views of one shape.
#pragma once

#include <string>

#include "runtime/program.h"

namespace dytanvo::rt::ops {

void l2_normalize(Program& program, const std::string& name, const Tensor& x, const Tensor& out, float eps = 1e-9f);

}  // namespace dytanvo::rt::ops
