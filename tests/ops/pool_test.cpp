// pool against PyTorch's F.max_pool2d / F.avg_pool2d (fixtures from gen_pool.py).
// Tolerance: max pooling is exact (0); average pooling 1e-5 of the output's largest
// magnitude (same summation order as PyTorch's CPU kernel; the division may be 2.5 ulp).
#include "runtime/ops/pool.h"

#include "runtime/error.h"

#include "support/test_support.h"

namespace dytanvo::test {
namespace {

class PoolTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(PoolTest, MatchesPyTorch) {
  const FixtureCase c = load_case("pool", GetParam());
  const auto& p = c.params;
  const rt::Shape xs = c.shape("x"), ys = c.shape("expected");
  const bool max = p["mode"] == "max";
  rt::ops::PoolGeometry g{p["kernel"][0], p["kernel"][1], p["stride"][0], p["stride"][1], p["pad"][0],
                          p["pad"][1],    p["dilation"][0], p["dilation"][1], p["ceil_mode"], p["count_include_pad"]};
  ASSERT_EQ(rt::ops::pool_output_shape(xs, g), ys);
  const int in_before = p["in_before"], in_after = p["in_after"];

  rt::Program program(context(), "pool_test");
  rt::Tensor parent = program.persistent({xs.n, in_before + xs.c + in_after, xs.h, xs.w}, "x.parent");
  rt::Tensor x = parent.channels(in_before, xs.c);
  GuardedOutput out = guarded_output(program, ys, "y", p["out_before"], p["out_after"]);
  rt::ops::pool(program, "pool", max ? rt::ops::PoolMode::Max : rt::ops::PoolMode::Avg, x, out.view, g);
  program.finalize();
  program.write(parent, std::vector<float>(size_t(parent.shape().numel()), 1e30f));
  program.write(x, c.floats("x"));
  plant_sentinels(program, out);
  program.run();
  expect_close(read_checked(program, out), c.floats("expected"), max ? 0.0 : 1e-5, GetParam());
}

INSTANTIATE_TEST_SUITE_P(Fixtures, PoolTest, ::testing::ValuesIn(case_names("pool")),
                         [](const auto& info) { return info.param; });

TEST_F(GpuTest, PoolRejectsWrongShapes) {
  rt::Program program(context(), "pool_shapes");
  rt::Tensor x = program.persistent({2, 3, 9, 12}, "x");
  const auto g = rt::ops::PoolGeometry::square(3, 2, 1);
  EXPECT_EQ(rt::ops::pool_output_shape(x.shape(), g), (rt::Shape{2, 3, 5, 6}));
  rt::Tensor wrong = program.persistent({2, 3, 5, 7}, "wrong");
  EXPECT_THROW(rt::ops::pool(program, "pool", rt::ops::PoolMode::Max, x, wrong, g), rt::RuntimeError);
  rt::Tensor channels = program.persistent({2, 4, 5, 6}, "channels");
  EXPECT_THROW(rt::ops::pool(program, "pool", rt::ops::PoolMode::Avg, x, channels, g), rt::RuntimeError);
  rt::Tensor good = program.persistent({2, 3, 5, 6}, "good");
  EXPECT_THROW(rt::ops::pool(program, "pool", rt::ops::PoolMode::Max, x, good, rt::ops::PoolGeometry::square(3, 2, 2)),
               rt::RuntimeError);  // padding above half the kernel
  EXPECT_THROW(rt::ops::pool(program, "pool", rt::ops::PoolMode::Max, x, good, rt::ops::PoolGeometry::square(3, 0, 1)),
               rt::RuntimeError);
  rt::Tensor tiny = program.persistent({1, 1, 2, 2}, "tiny");
  rt::Tensor tiny_out = program.persistent({1, 1, 1, 1}, "tiny_out");
  EXPECT_THROW(rt::ops::pool(program, "pool", rt::ops::PoolMode::Avg, tiny, tiny_out, rt::ops::PoolGeometry::square(3, 1)),
               rt::RuntimeError);
  EXPECT_NO_THROW(rt::ops::pool(program, "pool", rt::ops::PoolMode::Max, x, good, g));
}

}  // namespace
}  // namespace dytanvo::test
