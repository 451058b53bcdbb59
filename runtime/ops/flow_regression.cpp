#include "runtime/ops/flow_regression.h"

#include <cmath>

#include "runtime/error.h"
#include "runtime/ops/checks.h"

namespace dytanvo::rt::ops {
namespace {
constexpr uint32_t kLocalSize = 64;
}  // namespace

void flow_regression(Program& program, const std::string& name, const Tensor& cost, const Tensor& flow,
                     const Tensor& entropy, FlowRegressionOptions o) {
  expect_cost_volume(name, "cost volume", cost);
  const Dims& c = cost.dims();
  if (c[1] != c[2] || c[1] % 2 == 0 || c[1] > 17)
    throw RuntimeError(name + ": cost volume '" + cost.name() + "' " + c.str() +
                       " needs a square displacement plane of odd size up to 17");
  const int d = int(c[1] / 2), hyps = int(c[3]);
  if (o.window_radius < 0) throw RuntimeError(name + ": negative window radius");
  const Shape out_shape{int(c[0]), 2 * hyps, int(c[4]), int(c[5])};
  expect_shape(name, "flow", flow, out_shape);
  expect_shape(name, "entropy", entropy, out_shape);
  if (o.base) expect_shape(name, "base flow", *o.base, {int(c[0]), 2, int(c[4]), int(c[5])});
  const uint64_t plane = uint64_t(c[4]) * c[5], rows = plane * hyps;
  if (rows == 0) throw RuntimeError(name + ": cost volume '" + cost.name() + "' is empty");
  if (cost.extent() >= (uint64_t(1) << 32)) throw RuntimeError(name + ": cost volume '" + cost.name() + "' is too large");

  const int window = 2 * o.window_radius + 1, k = 2 * d + 1;
  Dispatch disp;
  disp.name = name;
  disp.shader = "flow_regression";
  disp.local_size = {kLocalSize, 1, 1};
  disp.constants = {uint32_t(d), uint32_t(o.window_radius), o.base ? 1u : 0u};
  const Tensor& base = o.base ? *o.base : cost;
  disp.bindings = {{flow, true}, {entropy, true}, {cost, false, true}, {base, false, true}};
  disp.push = {uint32_t(hyps), uint32_t(plane), uint32_t(flow.batch_stride()), uint32_t(entropy.batch_stride()),
               uint32_t(cost.stride(0)), uint32_t(o.base ? o.base->batch_stride() : 0),
               f32_bits(float(std::log(double(window * window)))), f32_bits(float(std::log(double(k * k))))};
  disp.groups = {uint32_t((rows + kLocalSize - 1) / kLocalSize), 1, uint32_t(c[0])};
  program.add(std::move(disp));
}

}  // namespace dytanvo::rt::ops
