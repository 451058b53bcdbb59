// linear against PyTorch's F.linear (fixtures from gen_linear.py).
// Tolerance: 1e-5 of the output's largest magnitude (float32 reordering of the in-long sums:
// the kernel splits K into strided partial sums, PyTorch's BLAS blocks it differently).
#include "runtime/ops/linear.h"

#include "runtime/error.h"

#include "support/test_support.h"

namespace dytanvo::test {
namespace {

constexpr double kRtol = 1e-5;

class LinearTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(LinearTest, MatchesPyTorch) {
  const FixtureCase c = load_case("linear", GetParam());
  const auto& p = c.params;
  const rt::Shape xs = c.shape("x"), ws = c.shape("weight"), ys = c.shape("expected");
  const int in_before = p["in_before"], in_after = p["in_after"];

  // k_split 0 = the device's choice; 1, 8 and 32 cover the other variants of the kernel.
  for (int k_split : {0, 1, 8, 32}) {
    SCOPED_TRACE("k_split " + std::to_string(k_split));
    rt::Program program(context(), "linear_test");
    const auto bias = c.has("bias") ? c.floats("bias") : std::vector<float>{};
    auto w = rt::ops::linear_weights(program, "fc", c.floats("weight"), bias, ws.h, ws.w);
    rt::Tensor parent = program.persistent({xs.n, in_before + xs.c + in_after, xs.h, xs.w}, "x.parent");
    rt::Tensor x = parent.channels(in_before, xs.c);
    GuardedOutput out = guarded_output(program, ys, "y", p["out_before"], p["out_after"]);
    rt::ops::linear(program, "fc", x, w, out.view, {fixture_activation(p["act"]), p["slope"]}, k_split);
    program.finalize();
    program.write(parent, std::vector<float>(size_t(parent.shape().numel()), 1e30f));
    program.write(x, c.floats("x"));
    plant_sentinels(program, out);
    program.run();
    expect_close(read_checked(program, out), c.floats("expected"), kRtol, GetParam());
  }
}

INSTANTIATE_TEST_SUITE_P(Fixtures, LinearTest, ::testing::ValuesIn(case_names("linear")),
                         [](const auto& info) { return info.param; });

TEST_F(GpuTest, LinearRejectsWrongShapes) {
  rt::Program program(context(), "linear_shapes");
  std::vector<float> weight(4 * 6, 0.0f);
  auto w = rt::ops::linear_weights(program, "fc", weight, {}, 4, 6);
  rt::Tensor x = program.persistent({2, 6, 1, 1}, "x");
  rt::Tensor x_wrong = program.persistent({2, 3, 1, 3}, "x_wrong");  // 9 values per item
  rt::Tensor y = program.persistent({2, 4, 1, 1}, "y");
  EXPECT_THROW(rt::ops::linear(program, "fc", x_wrong, w, y), rt::RuntimeError);
  rt::Tensor y_wrong = program.persistent({2, 5, 1, 1}, "y_wrong");
  EXPECT_THROW(rt::ops::linear(program, "fc", x, w, y_wrong), rt::RuntimeError);
  rt::Tensor y_batch = program.persistent({1, 4, 1, 1}, "y_batch");
  EXPECT_THROW(rt::ops::linear(program, "fc", x, w, y_batch), rt::RuntimeError);
  EXPECT_THROW(rt::ops::linear_weights(program, "bad", weight, {}, 5, 6), rt::RuntimeError);
  EXPECT_THROW(rt::ops::linear_weights(program, "bad_bias", weight, std::vector<float>(3, 0.0f), 4, 6),
               rt::RuntimeError);
  rt::Tensor x_hw = program.persistent({2, 1, 2, 3}, "x_hw");  // [n, 1, 2, 3] is 6 values per item
  EXPECT_THROW(rt::ops::linear(program, "fc", x, w, y, {}, 3), rt::RuntimeError);  // k_split not a power of 2
  EXPECT_NO_THROW(rt::ops::linear(program, "fc", x_hw, w, y));
}

}  // namespace
}  // namespace dytanvo::test
