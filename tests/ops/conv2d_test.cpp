// conv2d against PyTorch's F.conv2d (fixtures from gen_conv2d.py).
// Tolerance: 1e-5 of the output's largest magnitude (float32 reordering of the K-long sums).
#include "runtime/ops/conv2d.h"
#include "runtime/ops/winograd.h"

#include "runtime/error.h"

#include "support/test_support.h"

namespace dytanvo::test {
namespace {

constexpr double kRtol = 1e-5;

class Conv2dTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

rt::ops::Activation activation(const std::string& name) {
  if (name == "relu") return rt::ops::Activation::ReLU;
  if (name == "leaky") return rt::ops::Activation::LeakyReLU;
  return rt::ops::Activation::None;
}

rt::ops::Conv2dGeometry geometry_of(const nlohmann::json& p) {
  return {p["kernel"][0], p["kernel"][1], p["stride"][0], p["stride"][1], p["pad"][0],
          p["pad"][1],    p["dilation"][0], p["dilation"][1], p["groups"]};
}

TEST_P(Conv2dTest, MatchesPyTorch) {
  const FixtureCase c = load_case("conv2d", GetParam());
  const auto& p = c.params;
  const rt::Shape xs = c.shape("x"), ws = c.shape("weight"), ys = c.shape("expected");
  const rt::ops::Conv2dGeometry g = geometry_of(p);

  rt::Program program(context(), "conv2d_test");
  const auto weight = c.floats("weight");
  const auto bias = c.has("bias") ? c.floats("bias") : std::vector<float>{};
  auto w = rt::ops::conv2d_weights(program, "conv", weight, bias, ws.n, xs.c, g);
  rt::Tensor x = program.persistent(xs, "x");
  rt::Tensor residual;
  if (c.has("residual")) residual = program.persistent(ys, "residual");
  GuardedOutput out = guarded_output(program, ys, "y", p["slice_before"], p["slice_after"]);
  rt::ops::conv2d(program, "conv", x, w, out.view, {activation(p["act"]), p["slope"]},
                  residual.valid() ? &residual : nullptr);
  program.finalize();
  program.write(x, c.floats("x"));
  if (residual.valid()) program.write(residual, c.floats("residual"));
  plant_sentinels(program, out);
  program.run();
  expect_close(read_checked(program, out), c.floats("expected"), kRtol, GetParam());
}

INSTANTIATE_TEST_SUITE_P(Fixtures, Conv2dTest, ::testing::ValuesIn(case_names("conv2d")),
                         [](const auto& info) { return info.param; });

// The Winograd F(2x2,3x3) path on every fixture it applies to (3x3, stride 1, pad = dilation,
// batch 1), with input-channel chunks of a third of the channels so the chunk accumulation is
// exercised.
// Same tolerance as the direct convolution. Non-finite inputs are excluded: Winograd spreads a
// NaN/Inf over its 2x2 tile by design (see winograd.h).
bool winograd_case(const std::string& name) {
  if (name == "MISSING_FIXTURES") return true;  // keep it, so the suite fails loudly
  if (name == "nan_inf_propagation") return false;
  const FixtureCase c = load_case("conv2d", name);
  return rt::ops::winograd_applies(geometry_of(c.params)) && c.shape("x").n == 1;
}

std::vector<std::string> winograd_cases() {
  std::vector<std::string> names;
  for (const auto& n : case_names("conv2d"))
    if (winograd_case(n)) names.push_back(n);
  return names;
}

class WinogradTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(WinogradTest, MatchesPyTorch) {
  const FixtureCase c = load_case("conv2d", GetParam());
  const auto& p = c.params;
  const rt::Shape xs = c.shape("x"), ws = c.shape("weight"), ys = c.shape("expected");
  const rt::ops::Conv2dGeometry g = geometry_of(p);
  rt::Program program(context(), "winograd_test");
  const int chunk = std::max(1, (xs.c + 2) / 3);
  const auto bias = c.has("bias") ? c.floats("bias") : std::vector<float>{};
  auto w = rt::ops::winograd_weights(program, "conv", c.floats("weight"), bias, ws.n, xs.c, chunk, g.dil_h);
  const uint64_t tiles = rt::ops::winograd_tiles(xs.h, xs.w, g.dil_h);
  auto scratch = rt::ops::make_winograd_scratch(program, 16 * chunk * tiles, 16 * ws.n * tiles);
  rt::Tensor x = program.persistent(xs, "x");
  rt::Tensor residual;
  if (c.has("residual")) residual = program.persistent(ys, "residual");
  GuardedOutput out = guarded_output(program, ys, "y", p["slice_before"], p["slice_after"]);
  rt::ops::conv2d_winograd(program, "conv", x, w, out.view, scratch, {activation(p["act"]), p["slope"]},
                           residual.valid() ? &residual : nullptr);
  program.finalize();
  program.write(x, c.floats("x"));
  if (residual.valid()) program.write(residual, c.floats("residual"));
  plant_sentinels(program, out);
  program.run();
  expect_close(read_checked(program, out), c.floats("expected"), kRtol, GetParam() + " (Winograd)");
}

INSTANTIATE_TEST_SUITE_P(Fixtures, WinogradTest, ::testing::ValuesIn(winograd_cases()),
                         [](const auto& info) { return info.param; });

TEST_F(GpuTest, Conv2dRejectsWrongShapes) {
  rt::Program program(context(), "conv2d_shapes");
  std::vector<float> weight(4 * 3 * 9, 0.0f);
  auto w = rt::ops::conv2d_weights(program, "conv", weight, {}, 4, 3, rt::ops::Conv2dGeometry::square(3, 1, 1));
  rt::Tensor x = program.persistent({1, 2, 5, 5}, "x");
  rt::Tensor y = program.persistent({1, 4, 5, 5}, "y");
  EXPECT_THROW(rt::ops::conv2d(program, "conv", x, w, y), rt::RuntimeError);
  rt::Tensor x3 = program.persistent({1, 3, 5, 5}, "x3");
  rt::Tensor wrong = program.persistent({1, 4, 4, 5}, "wrong");
  EXPECT_THROW(rt::ops::conv2d(program, "conv", x3, w, wrong), rt::RuntimeError);
  EXPECT_THROW(rt::ops::conv2d_weights(program, "bad", weight, {}, 4, 3, rt::ops::Conv2dGeometry::square(3, 1, 1, 1, 2)),
               rt::RuntimeError);
}

}  // namespace
}  // namespace dytanvo::test
