// linear: fully connected y = act(x . W^T + b) (PyTorch nn.Linear, weight [out, in]). The input
// is any tensor whose batch items are [in] dense values (e.g. [n, c, h, w] flattened in NCHW
// order, c*h*w = in); the output any view with n items of `out` values ([n, out, 1, 1]).
#pragma once

#include <span>
#include <string>

#include "runtime/ops/activation.h"
#include "runtime/program.h"

namespace dytanvo::rt::ops {

// Weights packed for the kernel: [in/4][out rounded up to 8][4] (4 consecutive k of one
// output adjacent), zero padded.
struct LinearWeights {
  Tensor packed;
  Tensor bias;  // [out]; absent bias is stored as zeros
  int in = 0, out = 0;
};

LinearWeights linear_weights(Program& program, const std::string& name, std::span<const float> weight,
                             std::span<const float> bias, int out, int in);

// k_split: lanes splitting each output's K loop (a power of two <= 32); 0 picks per device.
void linear(Program& program, const std::string& name, const Tensor& x, const LinearWeights& w, const Tensor& out,
            Epilogue epilogue = {}, int k_split = 0);

}  // namespace dytanvo::rt::ops
