#include "runtime/ops/rigidity_costs.h"

#include <algorithm>
#include <cmath>

#include "runtime/error.h"
#include "runtime/ops/checks.h"

namespace dytanvo::rt::ops {
namespace {
constexpr uint32_t kLocalSize = 64;

void put(std::vector<float>& words, size_t at, std::span<const float> values) {
  std::copy(values.begin(), values.end(), words.begin() + at);
}
}  // namespace

std::vector<float> RigidityGeometry::pack() const {
  std::vector<float> w(kWords, 0.0f);
  put(w, 0, Kinv);
  put(w, 9, Kinv_n);
  put(w, 18, H01);
  put(w, 27, H01_inv);
  put(w, 36, F);
  put(w, 45, R);
  put(w, 54, t);
  put(w, 57, epipole);
  w[59] = sign_tz;
  w[60] = scale_x;
  w[61] = scale_y;
  return w;
}

void expect_rigidity_geometry(const std::string& op, const Tensor& geometry) {
  if (geometry.shape().numel() < RigidityGeometry::kWords || geometry.element() != Element::F32)
    throw RuntimeError(op + ": geometry '" + geometry.name() + "' must hold " +
                       std::to_string(RigidityGeometry::kWords) + " fp32 words");
}

std::vector<int> nearest_scale_indices(int n, double scale) {
  const int m = int(std::floor(double(n) * scale));
  const float sigma = float(1.0 / scale);
  std::vector<int> idx(std::max(m, 0));
  for (int d = 0; d < m; ++d) idx[d] = std::min(int(std::floor(float(d) * sigma)), n - 1);
  return idx;
}

void rigidity_costs(Program& program, const std::string& name, const RigidityInputs& in, double scale,
                    const Tensor& geometry, const Tensor& costs, const Tensor& points) {
  const int H = in.flow.h(), W = in.flow.w();
  expect_shape(name, "flow", in.flow, {1, 2, H, W});
  for (const auto* t : {&in.oor, &in.dchange, &in.dc_unc}) expect_shape(name, "full-resolution map", *t, {1, 1, H, W});
  const auto rows = nearest_scale_indices(H, scale), cols = nearest_scale_indices(W, scale);
  const int h = int(rows.size()), w = int(cols.size());
  if (h == 0 || w == 0) throw RuntimeError(name + ": sampling " + in.flow.shape().str() + " at scale " +
                                           std::to_string(scale) + " leaves no point");
  expect_shape(name, "disp", in.disp, {1, 1, h, w});
  expect_shape(name, "costs", costs, {1, 7, h, w});
  expect_shape(name, "points", points, {1, kRigidityPointChannels, h, w});
  expect_rigidity_geometry(name, geometry);
  std::vector<float> table;
  for (int r : rows) table.push_back(float(r));
  for (int c : cols) table.push_back(float(c));
  const Tensor t = program.flat_constant(name + ".grid", std::move(table), Element::F32);

  Dispatch d;
  d.name = name;
  d.shader = "rigidity_costs";
  d.local_size = {kLocalSize, 1, 1};
  d.bindings = {{costs, true},  {points, true},  {in.flow, false},   {in.oor, false},
                {in.dchange, false}, {in.dc_unc, false}, {in.disp, false}, {.tensor = geometry, .always_f32 = true},
                {.tensor = t, .always_f32 = true}};
  d.push = {uint32_t(H), uint32_t(W), uint32_t(h), uint32_t(w)};
  d.groups = {uint32_t((h * w + kLocalSize - 1) / kLocalSize), 1, 1};
  program.add(std::move(d));
}

}  // namespace dytanvo::rt::ops
