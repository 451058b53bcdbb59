#include "runtime/ops/depth_points.h"

#include "runtime/error.h"
#include "runtime/ops/checks.h"
#include "runtime/ops/rigidity_costs.h"

namespace dytanvo::rt::ops {
namespace {
constexpr uint32_t kLocalSize = 64;
}  // namespace

void depth_points(Program& program, const std::string& name, const Tensor& points, const Tensor& medians,
                  const Tensor& geometry, const Tensor& log_ratio, const Tensor& xs) {
  const int h = points.h(), w = points.w();
  expect_shape(name, "points", points, {1, kRigidityPointChannels, h, w});
  expect_shape(name, "medians", medians, {1, 3, 1, 1});
  expect_shape(name, "log_ratio", log_ratio, {1, 1, h, w});
  expect_shape(name, "xs", xs, {1, 6, h, w});
  expect_rigidity_geometry(name, geometry);
  const uint32_t n = uint32_t(h) * uint32_t(w);
  Dispatch d;
  d.name = name;
  d.shader = "depth_points";
  d.local_size = {kLocalSize, 1, 1};
  d.bindings = {{log_ratio, true}, {xs, true}, {points, false}, {medians, false}, {.tensor = geometry, .always_f32 = true}};
  d.push = {n};
  d.groups = {(n + kLocalSize - 1) / kLocalSize, 1, 1};
  program.add(std::move(d));
}

}  // namespace dytanvo::rt::ops
