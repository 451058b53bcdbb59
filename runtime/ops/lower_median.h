// lower_median: the element of sorted index (N - 1) / 2 of a dense tensor's N values (torch.median
// of a whole tensor: the lower of the two middle values for an even N), written to a one-element
// view. One workgroup (a radix select), for the small maps that need it (SegNet's 128 x 170 grid).
#pragma once

#include <string>

#include "runtime/program.h"

namespace dytanvo::rt::ops {

void lower_median(Program& program, const std::string& name, const Tensor& x, const Tensor& out);

}  // namespace dytanvo::rt::ops
