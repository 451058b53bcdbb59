// conv_transpose2d against PyTorch's F.conv_transpose2d (fixtures from gen_conv_transpose2d.py).
// Tolerance: 1e-5 of the output's largest magnitude (float32 reordering of the cin*taps sums).
// pwc_* cases also report the device time of the dispatch (best of 5 runs).
#include "runtime/ops/conv_transpose2d.h"

#include <algorithm>
#include <iostream>

#include "runtime/error.h"

#include "support/test_support.h"

namespace dytanvo::test {
namespace {

constexpr double kRtol = 1e-5;

class ConvTranspose2dTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(ConvTranspose2dTest, MatchesPyTorch) {
  const FixtureCase c = load_case("conv_transpose2d", GetParam());
  const auto& p = c.params;
  const rt::Shape xs = c.shape("x"), ws = c.shape("weight"), ys = c.shape("expected");
  rt::ops::ConvTranspose2dGeometry g{p["kernel"][0], p["kernel"][1], p["stride"][0], p["stride"][1],
                                     p["pad"][0],    p["pad"][1],    p["output_padding"][0], p["output_padding"][1]};
  const bool timed = GetParam().rfind("pwc_", 0) == 0;

  rt::Program program(context(), "conv_transpose2d_test");
  const auto weight = c.floats("weight");
  const auto bias = c.has("bias") ? c.floats("bias") : std::vector<float>{};
  auto w = rt::ops::conv_transpose2d_weights(program, "deconv", weight, bias, ws.n, ws.c, g);
  const int xb = p["x_before"], xa = p["x_after"];
  rt::Tensor x_parent = program.persistent({xs.n, xs.c + xb + xa, xs.h, xs.w}, "x");
  rt::Tensor x = x_parent.channels(xb, xs.c);
  GuardedOutput out = guarded_output(program, ys, "y", p["slice_before"], p["slice_after"]);
  rt::ops::conv_transpose2d(program, "deconv", x, w, out.view, {fixture_activation(p["act"]), p["slope"]});
  program.finalize(timed);
  program.write(x, c.floats("x"));
  plant_sentinels(program, out);
  program.run();
  expect_close(read_checked(program, out), c.floats("expected"), kRtol, GetParam());
  if (timed) print_best_time(program, "conv_transpose2d " + GetParam() + " " + xs.str() + " -> " + ys.str());
}

INSTANTIATE_TEST_SUITE_P(Fixtures, ConvTranspose2dTest, ::testing::ValuesIn(case_names("conv_transpose2d")),
                         [](const auto& info) { return info.param; });

TEST_F(GpuTest, ConvTranspose2dRejectsWrongShapes) {
  rt::Program program(context(), "conv_transpose2d_shapes");
  const auto g = rt::ops::ConvTranspose2dGeometry::square(4, 2, 1);
  std::vector<float> weight(3 * 2 * 16, 0.0f);
  auto w = rt::ops::conv_transpose2d_weights(program, "deconv", weight, {}, 3, 2, g);
  rt::Tensor x = program.persistent({1, 3, 5, 6}, "x");
  rt::Tensor good = program.persistent({1, 2, 10, 12}, "good");
  EXPECT_NO_THROW(rt::ops::conv_transpose2d(program, "deconv", x, w, good));
  // wrong input channels
  rt::Tensor x2 = program.persistent({1, 2, 5, 6}, "x2");
  EXPECT_THROW(rt::ops::conv_transpose2d(program, "deconv", x2, w, good), rt::RuntimeError);
  // wrong output size, channels, batch
  rt::Tensor y1 = program.persistent({1, 2, 10, 11}, "y1");
  rt::Tensor y2 = program.persistent({1, 3, 10, 12}, "y2");
  rt::Tensor y3 = program.persistent({2, 2, 10, 12}, "y3");
  EXPECT_THROW(rt::ops::conv_transpose2d(program, "deconv", x, w, y1), rt::RuntimeError);
  EXPECT_THROW(rt::ops::conv_transpose2d(program, "deconv", x, w, y2), rt::RuntimeError);
  EXPECT_THROW(rt::ops::conv_transpose2d(program, "deconv", x, w, y3), rt::RuntimeError);
  // wrong weight / bias sizes, output_padding >= stride
  EXPECT_THROW(rt::ops::conv_transpose2d_weights(program, "bad", weight, {}, 2, 2, g), rt::RuntimeError);
  std::vector<float> bias(3, 0.0f);
  EXPECT_THROW(rt::ops::conv_transpose2d_weights(program, "bad", weight, bias, 3, 2, g), rt::RuntimeError);
  EXPECT_THROW(rt::ops::conv_transpose2d_weights(program, "bad", weight, {}, 3, 2,
                                                 rt::ops::ConvTranspose2dGeometry::square(4, 2, 1, 2)),
               rt::RuntimeError);
  // padding so large that the output is empty
  std::vector<float> w1(3 * 2, 0.0f);
  auto tiny = rt::ops::conv_transpose2d_weights(program, "tiny", w1, {}, 3, 2, rt::ops::ConvTranspose2dGeometry::square(1, 1, 3));
  EXPECT_THROW(rt::ops::conv_transpose2d(program, "tiny", x, tiny, good), rt::RuntimeError);
}

}  // namespace
}  // namespace dytanvo::test
