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

}  // namespace dytanvo::rt::ops
