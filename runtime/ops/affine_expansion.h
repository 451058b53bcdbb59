// affine_expansion: rigidmask's optical expansion (segnet.md §4, `affine`): for each pixel of a
// flow field, the least-squares 2x2 affine map A between its 3x3 neighbourhood's reference points
// (x, y) and target points (x, y) + flow, centred on the pixel, with zero padding (a neighbour
// outside the map is the point (0, 0) in both sets, the reference's quirk); then
//   error = mean over the 9 neighbours of |A p_k - q_k|,
//   expansion = clamp(sqrt(max(|det A|, 1e-10)), 0.5, 2), set to 1 where error > 0.1,
//   neg_log = -ln(expansion) (the expansion net's input).
// flow [N, 2, H, W] (channel 0 = x); the outputs [N, 1, H, W] views.
#pragma once

#include <string>

#include "runtime/program.h"

namespace dytanvo::rt::ops {

void affine_expansion(Program& program, const std::string& name, const Tensor& flow, const Tensor& expansion,
                      const Tensor& error, const Tensor& neg_log);

}  // namespace dytanvo::rt::ops
