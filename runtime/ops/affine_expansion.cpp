#include "runtime/ops/affine_expansion.h"

#include "runtime/error.h"
#include "runtime/ops/checks.h"

namespace dytanvo::rt::ops {
namespace {
constexpr uint32_t kLocalSize = 64;
}  // namespace

void affine_expansion(Program& program, const std::string& name, const Tensor& flow, const Tensor& expansion,
                      const Tensor& error, const Tensor& neg_log) {
  expect_channels(name, "flow", flow, 2);
  const Shape out{flow.n(), 1, flow.h(), flow.w()};
  expect_shape(name, "expansion", expansion, out);
  expect_shape(name, "error", error, out);
  expect_shape(name, "neg_log", neg_log, out);
  const uint64_t plane = uint64_t(flow.shape().plane());
  if (plane == 0) throw RuntimeError(name + ": flow '" + flow.name() + "' is empty");
  Dispatch d;
  d.name = name;
  d.shader = "affine_expansion";
  d.local_size = {kLocalSize, 1, 1};
  d.bindings = {{expansion, true}, {error, true}, {neg_log, true}, {flow, false, true}};
  d.push = {uint32_t(flow.h()), uint32_t(flow.w()), uint32_t(expansion.batch_stride()), uint32_t(error.batch_stride()),
            uint32_t(neg_log.batch_stride()), uint32_t(flow.batch_stride())};
  d.groups = {uint32_t((plane + kLocalSize - 1) / kLocalSize), 1, uint32_t(flow.n())};
  program.add(std::move(d));
}

}  // namespace dytanvo::rt::ops
