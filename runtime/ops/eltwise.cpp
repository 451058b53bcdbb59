#include "runtime/ops/eltwise.h"

#include <algorithm>

#include "runtime/error.h"
#include "runtime/ops/checks.h"
#include "runtime/ops/variants.h"

namespace dytanvo::rt::ops {
namespace {

constexpr uint32_t kLocalSize = 64;

const char* op_name(EltwiseOp op) {
  switch (op) {
    case EltwiseOp::Copy: return "copy";
    case EltwiseOp::Add: return "add";
    case EltwiseOp::Mul: return "mul";
    case EltwiseOp::ScaleShift: return "scale_shift";
    case EltwiseOp::Clamp: return "clamp";
    case EltwiseOp::Exp: return "exp";
    case EltwiseOp::Log: return "log";
    case EltwiseOp::OneMinus: return "one_minus";
    case EltwiseOp::ZeroWhereMask: return "zero_where_mask";
    case EltwiseOp::Threshold: return "threshold";
    case EltwiseOp::Sigmoid: return "sigmoid";
    case EltwiseOp::ScaleLeakyReLU: return "scale_leaky_relu";
  }
  return "?";
}

}  // namespace

bool eltwise_is_binary(EltwiseOp op) {
  return op == EltwiseOp::Add || op == EltwiseOp::Mul || op == EltwiseOp::ZeroWhereMask;
}

void eltwise(Program& program, const std::string& name, EltwiseOp op, const Tensor& x, const Tensor& out,
             const Tensor* b, float p0, float p1) {
  if (uint32_t(op) > uint32_t(EltwiseOp::ScaleLeakyReLU)) throw RuntimeError(name + ": unknown elementwise op");
  const std::string what = name + " (" + op_name(op) + ")";
  expect_shape(what, "output", out, x.shape());
  uint32_t b_bcast_c = 0, b_bstride = 0;
  if (eltwise_is_binary(op)) {
    if (!b) throw RuntimeError(what + ": needs a second operand");
    if (b->h() != x.h() || b->w() != x.w() || (b->c() != x.c() && b->c() != 1) || (b->n() != x.n() && b->n() != 1))
      throw RuntimeError(what + ": operand '" + b->name() + "' has shape " + b->shape().str() + ", expected " +
                         x.shape().str() + " or [" + (x.n() == 1 ? "1" : std::to_string(x.n()) + " or 1") + "," +
                         std::to_string(x.c()) + " or 1," + std::to_string(x.h()) + "," + std::to_string(x.w()) +
                         "]");
    b_bcast_c = b->c() != x.c() ? 1u : 0u;
    b_bstride = b->n() == x.n() ? uint32_t(b->batch_stride()) : 0u;
  } else if (b) {
    throw RuntimeError(what + ": takes no second operand");
  }
  if (op == EltwiseOp::Clamp && !(p0 <= p1))
    throw RuntimeError(what + ": lower bound " + std::to_string(p0) + " is above upper bound " + std::to_string(p1));

  const uint64_t total = uint64_t(x.c()) * x.shape().plane();
  if (total >= (uint64_t(1) << 32)) throw RuntimeError(what + ": tensor '" + x.name() + "' is too large");
  // A copy of whole texels moves 4 elements per invocation (eltwise.comp's COPY_QUADS).
  auto on_texels = [](const Tensor& t) { return t.offset_in_slot() % 4 == 0 && t.batch_stride() % 4 == 0; };
  const bool quads = op == EltwiseOp::Copy && total % 4 == 0 && on_texels(x) && on_texels(out);
  const uint64_t invocations = quads ? total / 4 : total;
  const uint64_t groups = std::max<uint64_t>(1, (invocations + kLocalSize - 1) / kLocalSize);
  const uint32_t gx = uint32_t(std::min<uint64_t>(groups, 32768));
  const uint32_t gy = uint32_t((groups + gx - 1) / gx);

  Dispatch d;
  d.name = name;
  d.shader = quads ? with_wide_stores(program, "eltwise") : "eltwise";
  d.local_size = {kLocalSize, 1, 1};
  d.constants = {uint32_t(op), quads ? 1u : 0u};
  d.bindings = {{out, true}, {x, false, true, quads ? 4 : 1}, {b ? *b : x, false, true}};
  d.push = {uint32_t(invocations), uint32_t(x.shape().plane()), uint32_t(out.batch_stride()), uint32_t(x.batch_stride()),
            b_bstride, b_bcast_c, f32_bits(p0), f32_bits(p1)};
  d.groups = {gx, gy, uint32_t(x.n())};
  program.add(std::move(d));
}

}  // namespace dytanvo::rt::ops
