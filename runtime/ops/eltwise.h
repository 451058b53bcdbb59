// eltwise: elementwise ops on NCHW views (inputs and output may be channel slices of larger
// tensors). Binary ops take a second operand `b` with the output's height and width and
// either the same channel count or 1 channel (broadcast over channels), and either the same
// batch count or 1 (broadcast over the batch). In-place use (out aliasing x) is allowed.
#pragma once

#include <string>

#include "runtime/program.h"

namespace dytanvo::rt::ops {

enum class EltwiseOp : uint32_t {
  Copy = 0,           // x
  Add = 1,            // x + b
  Mul = 2,            // x * b
  ScaleShift = 3,     // p0 * x + p1
  Clamp = 4,          // min(max(x, p0), p1); NaN stays NaN (torch.clamp)
  Exp = 5,            // exp(x)
  Log = 6,            // log(x)
  OneMinus = 7,       // 1 - x
  ZeroWhereMask = 8,  // b > 0 ? 0 : x  (the pose input's "flow[mask > 0] = 0"; NaN mask keeps x)
  Threshold = 9,      // x > p0 ? 1 : 0  (NaN -> 0)
  Sigmoid = 10,       // 1 / (1 + exp(-x))
  ScaleLeakyReLU = 11,  // LeakyReLU(p0 * x) with slope p1 (pyramid pooling's LReLU(sum / 2))
};

bool eltwise_is_binary(EltwiseOp op);

// out = op(x[, b]; p0, p1). `b` is required for binary ops and must be null otherwise.
void eltwise(Program& program, const std::string& name, EltwiseOp op, const Tensor& x, const Tensor& out,
             const Tensor* b = nullptr, float p0 = 0.0f, float p1 = 0.0f);

// Convenience wrappers.
inline void copy(Program& p, const std::string& name, const Tensor& x, const Tensor& out) {
  eltwise(p, name, EltwiseOp::Copy, x, out);
}
inline void add(Program& p, const std::string& name, const Tensor& x, const Tensor& b, const Tensor& out) {
  eltwise(p, name, EltwiseOp::Add, x, out, &b);
}
inline void mul(Program& p, const std::string& name, const Tensor& x, const Tensor& b, const Tensor& out) {
  eltwise(p, name, EltwiseOp::Mul, x, out, &b);
}
inline void scale_shift(Program& p, const std::string& name, const Tensor& x, float scale, float shift,
                        const Tensor& out) {
  eltwise(p, name, EltwiseOp::ScaleShift, x, out, nullptr, scale, shift);
}
inline void clamp(Program& p, const std::string& name, const Tensor& x, float lo, float hi, const Tensor& out) {
  eltwise(p, name, EltwiseOp::Clamp, x, out, nullptr, lo, hi);
}
inline void one_minus(Program& p, const std::string& name, const Tensor& x, const Tensor& out) {
  eltwise(p, name, EltwiseOp::OneMinus, x, out);
}
inline void zero_where_mask(Program& p, const std::string& name, const Tensor& x, const Tensor& mask,
                            const Tensor& out) {
  eltwise(p, name, EltwiseOp::ZeroWhereMask, x, out, &mask);
}
inline void threshold(Program& p, const std::string& name, const Tensor& x, float t, const Tensor& out) {
  eltwise(p, name, EltwiseOp::Threshold, x, out, nullptr, t);
}

}  // namespace dytanvo::rt::ops
