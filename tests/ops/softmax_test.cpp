// softmax over channels against PyTorch's F.softmax (fixtures from gen_softmax.py).
// Tolerance: element by element within kMaxUlp units in the last place of PyTorch's value
// (exp of x - max is ~1 ulp on both sides; the K-term sum and the division add a few
// roundings), plus 1e-6 of the largest magnitude; values below FLT_MIN, which a device may
// flush, only take the latter bound. NaN/Inf must agree exactly.
#include "runtime/ops/softmax.h"

#include <cmath>
#include <cstring>

#include "runtime/error.h"

#include "support/op_check.h"

namespace dytanvo::test {
namespace {

constexpr int64_t kMaxUlp = 8;

class SoftmaxTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

int64_t ordered_bits(float f) {
  int32_t i;
  std::memcpy(&i, &f, 4);
  return i < 0 ? -int64_t(i & 0x7fffffff) : int64_t(i);
}

TEST_P(SoftmaxTest, MatchesPyTorch) {
  const FixtureCase c = load_case("softmax", GetParam());
  const auto& p = c.params;
  const rt::Shape xs = c.shape("x");
  const int in_before = p["in_before"], in_after = p["in_after"];

  rt::Program program(context(), "softmax_test");
  rt::Tensor parent = program.persistent({xs.n, in_before + xs.c + in_after, xs.h, xs.w}, "x.parent");
  rt::Tensor x = parent.channels(in_before, xs.c);
  GuardedOutput out = guarded_output(program, xs, "y", p["out_before"], p["out_after"]);
  rt::ops::softmax_channels(program, "softmax", x, out.view, p["interleave"]);
  program.finalize();
  program.write(parent, std::vector<float>(size_t(parent.shape().numel()), 1e30f));
  program.write(x, c.floats("x"));
  plant_sentinels(program, out);
  program.run();
  const auto got = read_checked(program, out);
  const auto want = c.floats("expected");
  expect_close(got, want, 1e-6, GetParam());
  size_t bad = 0;
  int64_t worst = 0;
  for (size_t i = 0; i < want.size(); ++i) {
    if (!std::isfinite(want[i]) || !std::isfinite(got[i]) || std::fabs(want[i]) < 1.17549435e-38f) continue;
    const int64_t d = std::llabs(ordered_bits(got[i]) - ordered_bits(want[i]));
    worst = std::max(worst, d);
    if (d > kMaxUlp && bad++ < 5)
      ADD_FAILURE() << GetParam() << ": element " << i << " gpu=" << got[i] << " ref=" << want[i] << " (" << d << " ulp)";
  }
  EXPECT_EQ(bad, 0u) << GetParam() << ": " << bad << " elements beyond " << kMaxUlp << " ulp";
  RecordProperty("worst_ulp", std::to_string(worst));
}

INSTANTIATE_TEST_SUITE_P(Fixtures, SoftmaxTest, ::testing::ValuesIn(case_names("softmax")),
                         [](const auto& info) { return info.param; });

class SoftmaxWeightedSumTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

// The weighted sum's K products are rounded and summed in PyTorch's order (k = 0, 1, ...): 1e-6
// of the largest magnitude, as the softmax itself; in fp16 storage 2e-3 (inputs rounded to fp16).
TEST_P(SoftmaxWeightedSumTest, MatchesPyTorch) {
  const FixtureCase c = load_case("softmax_weighted_sum", GetParam());
  OpCheck check;
  check.inputs = {"logits", "values"};
  check.outputs = {"expected"};
  check.record = [](rt::Program& program, const Tensors& in, const Tensors& out) {
    rt::ops::softmax_weighted_sum(program, "fusion", in.at("logits"), in.at("values"), out.at("expected"), 2);
  };
  check.rtol = 1e-6;
  // Logits of magnitude ~100 rounded to fp16 move the softmax by far more than the op does.
  check.rtol_fp16 = GetParam().find("large_logits") == std::string::npos ? 2e-3 : 0;
  check_op(c, check, GetParam());
}

INSTANTIATE_TEST_SUITE_P(Fixtures, SoftmaxWeightedSumTest, ::testing::ValuesIn(case_names("softmax_weighted_sum")),
                         [](const auto& info) { return info.param; });

TEST_F(GpuTest, SoftmaxRejectsWrongShapes) {
  rt::Program program(context(), "softmax_shapes");
  rt::Tensor x = program.persistent({2, 6, 5, 7}, "x");
  rt::Tensor y_wrong = program.persistent({2, 6, 5, 6}, "y_wrong");
  EXPECT_THROW(rt::ops::softmax_channels(program, "softmax", x, y_wrong), rt::RuntimeError);
  rt::Tensor y_c = program.persistent({2, 5, 5, 7}, "y_c");
  EXPECT_THROW(rt::ops::softmax_channels(program, "softmax", x, y_c), rt::RuntimeError);
  rt::Tensor y = program.persistent({2, 6, 5, 7}, "y");
  EXPECT_THROW(rt::ops::softmax_channels(program, "softmax", x, y, 4), rt::RuntimeError);  // 4 does not divide 6
  EXPECT_THROW(rt::ops::softmax_channels(program, "softmax", x, y, 0), rt::RuntimeError);
  EXPECT_NO_THROW(rt::ops::softmax_channels(program, "softmax", x, y, 3));
  rt::Tensor sum = program.persistent({2, 2, 5, 7}, "sum");
  EXPECT_THROW(rt::ops::softmax_weighted_sum(program, "fusion", x, y_c, sum, 2), rt::RuntimeError);  // values
  EXPECT_THROW(rt::ops::softmax_weighted_sum(program, "fusion", x, y, y, 2), rt::RuntimeError);      // output
  EXPECT_NO_THROW(rt::ops::softmax_weighted_sum(program, "fusion", x, y, sum, 2));
}

}  // namespace
}  // namespace dytanvo::test
