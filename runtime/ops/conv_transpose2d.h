// conv_transpose2d (PyTorch ConvTranspose2d): any kernel size, stride, padding and
// output_padding; dilation 1 and groups 1 only (all DytanVO uses). Optional bias, fused
// activation, output into any view (e.g. a channel slice of a concatenation).
//
// Computed as a gather: every output pixel sums only the taps that land on it, so there are
// no atomics and no zero-inserted input. Outputs are split into stride_h x stride_w phases
// (Y mod sh, X mod sw); within one phase every pixel uses the same kernel taps, so the
// weights an invocation reads are uniform across the workgroup.
#pragma once

#include <optional>
#include <span>
#include <string>

#include "runtime/ops/activation.h"
#include "runtime/program.h"

namespace dytanvo::rt::ops {

struct ConvTranspose2dGeometry {
  int kh = 4, kw = 4;
  int stride_h = 2, stride_w = 2;
  int pad_h = 1, pad_w = 1;
  int out_pad_h = 0, out_pad_w = 0;  // output_padding, must be < stride
  static ConvTranspose2dGeometry square(int k, int stride, int pad, int output_padding = 0) {
    return {k, k, stride, stride, pad, pad, output_padding, output_padding};
  }
};

// Weights packed for the kernel: PyTorch layout [cin, cout, kh, kw] in; out, blocks of
// `block` output channels laid out [block][ky][kx][ci][block lanes, at least 4] (zero padded),
// read as RGBA texels.
struct ConvTranspose2dWeights {
  Tensor packed;
  std::optional<Tensor> bias;
  int cout = 0, cin = 0;
  int block = 8;  // output channels per invocation: 1, 2, 4 or 8
  ConvTranspose2dGeometry geometry;
};

ConvTranspose2dWeights conv_transpose2d_weights(Program& program, const std::string& name, std::span<const float> weight,
                                                std::span<const float> bias, int cin, int cout,
                                                ConvTranspose2dGeometry geometry);

// [n, cout, (h-1)*sh - 2*ph + kh + oph, (w-1)*sw - 2*pw + kw + opw]
Shape conv_transpose2d_output_shape(const Shape& input, const ConvTranspose2dWeights& w);

// out = act(conv_transpose(x) + bias). `out` must have conv_transpose2d_output_shape(x); x and
// out may be views.
void conv_transpose2d(Program& program, const std::string& name, const Tensor& x, const ConvTranspose2dWeights& w,
                      const Tensor& out, Epilogue epilogue = {});

// Multiply-accumulates of one call (= h*w*cin*cout*kh*kw, every tap counted once).
double conv_transpose2d_macs(const Shape& input, const ConvTranspose2dWeights& w);

}  // namespace dytanvo::rt::ops
