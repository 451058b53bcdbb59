// pool: 2-D max and average pooling on NCHW views (PyTorch F.max_pool2d / F.avg_pool2d):
// kernel, stride, padding, dilation (max only), ceil_mode, count_include_pad (avg).
// Max pooling pads with -inf implicitly and propagates NaN like PyTorch.
#pragma once

#include <string>

#include "runtime/program.h"

namespace dytanvo::rt::ops {

enum class PoolMode { Max = 0, Avg = 1 };

struct PoolGeometry {
  int kh = 2, kw = 2;
  int stride_h = 2, stride_w = 2;
  int pad_h = 0, pad_w = 0;
  int dil_h = 1, dil_w = 1;  // max pooling only
  bool ceil_mode = false;
  bool count_include_pad = true;  // avg pooling only (PyTorch's default)
  static PoolGeometry square(int k, int stride, int pad = 0) { return {k, k, stride, stride, pad, pad}; }
};

Shape pool_output_shape(const Shape& input, const PoolGeometry& g);

// `out` must have pool_output_shape(x); both may be views.
void pool(Program& program, const std::string& name, PoolMode mode, const Tensor& x, const Tensor& out,
          const PoolGeometry& geometry);

}  // namespace dytanvo::rt::ops
