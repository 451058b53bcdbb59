#include "runtime/ops/softmax.h"

#include <algorithm>

#include "runtime/error.h"
#include "runtime/ops/checks.h"

namespace dytanvo::rt::ops {
namespace {
constexpr uint32_t kLocalSize = 64;

// Checks shared by both ops; the dispatch over (group, pixel) of every batch item.
Dispatch softmax_dispatch(const std::string& name, const Tensor& x, int interleave) {
  if (interleave <= 0 || x.c() % interleave != 0)
    throw RuntimeError(name + ": interleave " + std::to_string(interleave) + " must divide the " +
                       std::to_string(x.c()) + " channels of '" + x.name() + "' " + x.shape().str());
  if (x.c() == 0 || x.shape().plane() == 0) throw RuntimeError(name + ": input '" + x.name() + "' is empty");
  if (uint64_t(x.c()) * x.shape().plane() >= (uint64_t(1) << 32))
    throw RuntimeError(name + ": tensor '" + x.name() + "' is too large");
  const uint64_t total = uint64_t(interleave) * x.shape().plane();
  const uint64_t groups = (total + kLocalSize - 1) / kLocalSize;
  const uint32_t gx = uint32_t(std::min<uint64_t>(groups, 32768));
  const uint32_t gy = uint32_t((groups + gx - 1) / gx);
  Dispatch d;
  d.name = name;
  d.shader = "softmax";
  d.local_size = {kLocalSize, 1, 1};
  d.groups = {gx, gy, uint32_t(x.n())};
  return d;
}

}  // namespace

void softmax_channels(Program& program, const std::string& name, const Tensor& x, const Tensor& out, int interleave) {
  expect_shape(name, "output", out, x.shape());
  Dispatch d = softmax_dispatch(name, x, interleave);
  d.constants = {0u};
  d.bindings = {{out, true}, {x, false}, {x, false}};
  d.push = {uint32_t(x.c() / interleave), uint32_t(interleave), uint32_t(x.shape().plane()),
            uint32_t(x.batch_stride()), uint32_t(out.batch_stride()), uint32_t(x.batch_stride())};
  program.add(std::move(d));
}

void softmax_weighted_sum(Program& program, const std::string& name, const Tensor& logits, const Tensor& values,
                          const Tensor& out, int interleave) {
  expect_shape(name, "values", values, logits.shape());
  Dispatch d = softmax_dispatch(name, logits, interleave);
  expect_shape(name, "output", out, {logits.n(), interleave, logits.h(), logits.w()});
  d.constants = {1u};
  d.bindings = {{out, true}, {logits, false}, {values, false}};
  d.push = {uint32_t(logits.c() / interleave), uint32_t(interleave), uint32_t(logits.shape().plane()),
            uint32_t(logits.batch_stride()), uint32_t(out.batch_stride()), uint32_t(values.batch_stride())};
  program.add(std::move(d));
}

}  // namespace dytanvo::rt::ops
