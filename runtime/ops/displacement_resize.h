// displacement_resize: bilinear resize (align_corners False, segnet.md §0.1 BL) of a cost
// volume's displacement plane, optionally plus an addend of the output's dims:
//   out[n, u', v', c, y, x] = BL(x[n, :, :, c, y, x] -> (U', V'))[u', v'] (+ add[n, u', v', c, y, x])
// butterfly4D's up-sampling of the coarser branch (§3.3 steps 5-6: trilinear over the (u, v, h*w)
// view with the last axis kept, which is exactly this) before it is added to the finer one.
// x, add and out dense cost volumes {N, U, V, C, H, W} (runtime/ops/displacement_conv.h).
#pragma once

#include <string>

#include "runtime/program.h"

namespace dytanvo::rt::ops {

void displacement_resize(Program& program, const std::string& name, const Tensor& x, const Tensor& out,
                         const Tensor* add = nullptr);

}  // namespace dytanvo::rt::ops
