// resize against PyTorch's F.interpolate (fixtures from gen_resize.py).
// Tolerance: 1e-5 of the output's largest magnitude. The index tables are bit-identical to
// torch 1.13's; the remaining difference is the rounding of the 2-tap/4-tap weighted sums
// (PyTorch's CPU build may contract them into FMAs), a few ulp at most.
#include "runtime/ops/resize.h"

#include "runtime/error.h"

#include "support/test_support.h"

namespace dytanvo::test {
namespace {

constexpr double kRtol = 1e-5;

class ResizeTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(ResizeTest, MatchesPyTorch) {
  const FixtureCase c = load_case("resize", GetParam());
  const auto& p = c.params;
  const rt::Shape xs = c.shape("x"), ys = c.shape("expected");
  rt::ops::ResizeOptions o;
  o.mode = p["mode"] == "nearest" ? rt::ops::ResizeMode::Nearest : rt::ops::ResizeMode::Bilinear;
  o.align_corners = p["align_corners"];
  o.scale_h = p["scale"][0];
  o.scale_w = p["scale"][1];
  o.multiply = p["multiply"];
  const int in_before = p["in_before"], in_after = p["in_after"];

  rt::Program program(context(), "resize_test");
  rt::Tensor parent = program.persistent({xs.n, in_before + xs.c + in_after, xs.h, xs.w}, "x.parent");
  rt::Tensor x = parent.channels(in_before, xs.c);
  rt::Tensor add;
  if (c.has("add")) add = program.persistent(ys, "add");
  GuardedOutput out = guarded_output(program, ys, "y", p["out_before"], p["out_after"]);
  rt::ops::resize(program, "resize", x, out.view, o, add.valid() ? &add : nullptr);
  program.finalize();
  // Channels outside the input slice hold values the op must not read.
  program.write(parent, std::vector<float>(size_t(parent.shape().numel()), 1e30f));
  program.write(x, c.floats("x"));
  if (add.valid()) program.write(add, c.floats("add"));
  plant_sentinels(program, out);
  program.run();
  expect_close(read_checked(program, out), c.floats("expected"), kRtol, GetParam());
}

INSTANTIATE_TEST_SUITE_P(Fixtures, ResizeTest, ::testing::ValuesIn(case_names("resize")),
                         [](const auto& info) { return info.param; });

TEST_F(GpuTest, ResizeRejectsWrongShapes) {
  rt::Program program(context(), "resize_shapes");
  rt::Tensor x = program.persistent({2, 3, 5, 7}, "x");
  rt::Tensor channels = program.persistent({2, 4, 10, 14}, "channels");
  EXPECT_THROW(rt::ops::resize(program, "resize", x, channels), rt::RuntimeError);
  rt::Tensor batch = program.persistent({1, 3, 10, 14}, "batch");
  EXPECT_THROW(rt::ops::resize(program, "resize", x, batch), rt::RuntimeError);
  rt::ops::ResizeOptions by2;
  by2.scale_h = by2.scale_w = 2.0;
  rt::Tensor wrong_size = program.persistent({2, 3, 10, 13}, "wrong_size");
  EXPECT_THROW(rt::ops::resize(program, "resize", x, wrong_size, by2), rt::RuntimeError);
  rt::Tensor good = program.persistent({2, 3, 10, 14}, "good");
  rt::ops::ResizeOptions one_scale;
  one_scale.scale_h = 2.0;
  EXPECT_THROW(rt::ops::resize(program, "resize", x, good, one_scale), rt::RuntimeError);
  rt::Tensor bad_add = program.persistent({2, 3, 10, 15}, "bad_add");
  EXPECT_THROW(rt::ops::resize(program, "resize", x, good, by2, &bad_add), rt::RuntimeError);
  rt::Tensor empty = program.persistent({2, 3, 0, 14}, "empty");
  EXPECT_THROW(rt::ops::resize(program, "resize", x, empty), rt::RuntimeError);
  EXPECT_NO_THROW(rt::ops::resize(program, "resize", x, good, by2));
}

}  // namespace
}  // namespace dytanvo::test
