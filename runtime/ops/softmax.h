// softmax over the channel dimension of NCHW views (F.softmax(x, dim=1)), numerically stable
// (the per-pixel maximum is subtracted first). With `interleave` G > 1 the channels are read
// as [K, G] (channel k * G + g) and the softmax runs over k for every g separately: this is
// F.softmax(x.view(n, K, G, h, w), dim=1), e.g. SegNet's hypothesis fusion with G = 2.
#pragma once

#include <string>

#include "runtime/program.h"

namespace dytanvo::rt::ops {

void softmax_channels(Program& program, const std::string& name, const Tensor& x, const Tensor& out,
                      int interleave = 1);

// out[n, g] = sum_k softmax_k(logits)[k * G + g] * values[n, k * G + g] with G = interleave, the
// softmax as above; values has the logits' shape, out [N, G, H, W]. SegNet's hypothesis fusion
// (segnet.md §3.2 step 9): (F.softmax(va.view(b, K, 2, h, w), 1) * flowh.view(b, K, 2, h, w)).sum(1).
void softmax_weighted_sum(Program& program, const std::string& name, const Tensor& logits, const Tensor& values,
                          const Tensor& out, int interleave);

}  // namespace dytanvo::rt::ops
