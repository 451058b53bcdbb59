// eltwise against PyTorch (fixtures from gen_eltwise.py).
// Tolerances: copy, add, mul, clamp, one_minus, zero_where_mask and threshold are single IEEE
// operations or selections, so they must match exactly (0). scale_shift may be contracted to
// one FMA: 1e-6 of the largest magnitude. exp, log and sigmoid: within kMaxUlp units in the
// last place of PyTorch's value, element by element (both sides are ~1 ulp implementations:
// Cephes-style polynomials here, SLEEF in PyTorch), plus 1e-6 of the largest magnitude; values
// below FLT_MIN, which a device may flush, only take the latter bound.
#include "runtime/ops/eltwise.h"

#include <cmath>
#include <cstring>

#include "runtime/error.h"

#include "support/test_support.h"

namespace dytanvo::test {
namespace {

constexpr int64_t kMaxUlp = 4;

class EltwiseTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

rt::ops::EltwiseOp op_of(const std::string& name) {
  using rt::ops::EltwiseOp;
  static const std::pair<const char*, EltwiseOp> table[] = {
      {"copy", EltwiseOp::Copy},          {"add", EltwiseOp::Add},
      {"mul", EltwiseOp::Mul},            {"scale_shift", EltwiseOp::ScaleShift},
      {"clamp", EltwiseOp::Clamp},        {"exp", EltwiseOp::Exp},
      {"log", EltwiseOp::Log},            {"one_minus", EltwiseOp::OneMinus},
      {"zero_where_mask", EltwiseOp::ZeroWhereMask}, {"threshold", EltwiseOp::Threshold},
      {"sigmoid", EltwiseOp::Sigmoid},    {"scale_leaky_relu", EltwiseOp::ScaleLeakyReLU}};
  for (const auto& [n, op] : table)
    if (name == n) return op;
  throw std::runtime_error("unknown op " + name);
}

int64_t ordered_bits(float f) {
  int32_t i;
  std::memcpy(&i, &f, 4);
  return i < 0 ? -int64_t(i & 0x7fffffff) : int64_t(i);
}

void expect_ulp(const std::vector<float>& gpu, const std::vector<float>& ref, int64_t max_ulp, const std::string& what) {
  ASSERT_EQ(gpu.size(), ref.size());
  size_t bad = 0;
  int64_t worst = 0;
  for (size_t i = 0; i < ref.size(); ++i) {
    if (!std::isfinite(ref[i]) || !std::isfinite(gpu[i]) || std::fabs(ref[i]) < 1.17549435e-38f) continue;
    const int64_t d = std::llabs(ordered_bits(gpu[i]) - ordered_bits(ref[i]));
    worst = std::max(worst, d);
    if (d > max_ulp && bad++ < 5)
      ADD_FAILURE() << what << ": element " << i << " gpu=" << gpu[i] << " ref=" << ref[i] << " (" << d << " ulp)";
  }
  EXPECT_EQ(bad, 0u) << what << ": " << bad << " elements beyond " << max_ulp << " ulp";
  ::testing::Test::RecordProperty("worst_ulp", std::to_string(worst));
}

TEST_P(EltwiseTest, MatchesPyTorch) {
  const FixtureCase c = load_case("eltwise", GetParam());
  const auto& p = c.params;
  const std::string op_name = p["op"];
  const rt::ops::EltwiseOp op = op_of(op_name);
  const rt::Shape xs = c.shape("x"), ys = c.shape("expected");
  const int in_before = p["in_before"], in_after = p["in_after"], b_before = p["b_before"], b_after = p["b_after"];

  rt::Program program(context(), "eltwise_test");
  rt::Tensor parent = program.persistent({xs.n, in_before + xs.c + in_after, xs.h, xs.w}, "x.parent");
  rt::Tensor x = parent.channels(in_before, xs.c);
  rt::Tensor b_parent, b;
  if (c.has("b")) {
    const rt::Shape bs = c.shape("b");
    b_parent = program.persistent({bs.n, b_before + bs.c + b_after, bs.h, bs.w}, "b.parent");
    b = b_parent.channels(b_before, bs.c);
  }
  GuardedOutput out = guarded_output(program, ys, "y", p["out_before"], p["out_after"]);
  rt::ops::eltwise(program, op_name, op, x, out.view, b.valid() ? &b : nullptr, p["p0"], p["p1"]);
  program.finalize();
  program.write(parent, std::vector<float>(size_t(parent.shape().numel()), 1e30f));
  program.write(x, c.floats("x"));
  if (b.valid()) {
    program.write(b_parent, std::vector<float>(size_t(b_parent.shape().numel()), 1e30f));
    program.write(b, c.floats("b"));
  }
  plant_sentinels(program, out);
  program.run();
  const auto got = read_checked(program, out);
  const auto want = c.floats("expected");
  const bool transcendental = op == rt::ops::EltwiseOp::Exp || op == rt::ops::EltwiseOp::Log ||
                              op == rt::ops::EltwiseOp::Sigmoid;
  const bool exact = !transcendental && op != rt::ops::EltwiseOp::ScaleShift;
  expect_close(got, want, exact ? 0.0 : 1e-6, GetParam());
  if (transcendental) expect_ulp(got, want, kMaxUlp, GetParam());
}

INSTANTIATE_TEST_SUITE_P(Fixtures, EltwiseTest, ::testing::ValuesIn(case_names("eltwise")),
                         [](const auto& info) { return info.param; });

// A copy of whole texels (element count, offsets and batch strides multiples of 4, as the
// decoders' feature copies) moves 4 elements per invocation; into a channel slice of a larger
// tensor, whose other channels stay as they were; with the wide and the plain stores.
TEST_F(GpuTest, EltwiseCopiesWholeTexels) {
  for (const char* wide : {"1", "0"}) {
    rt::ScopedTuning stores(context(), "DYTANVO_WIDE_STORES", wide);
    rt::Program program(context(), "eltwise_copy_texels");
    rt::Tensor x = program.persistent({2, 3, 4, 8}, "x");
    rt::Tensor parent = program.persistent({2, 5, 4, 8}, "parent");
    rt::ops::copy(program, "copy", x, parent.channels(1, 3));
    program.finalize();
    std::vector<float> values(size_t(x.shape().numel()));
    for (size_t i = 0; i < values.size(); ++i) values[i] = float(i) * 0.25f - 7.0f;
    program.write(x, values);
    program.write(parent, std::vector<float>(size_t(parent.shape().numel()), -1.0f));
    program.run();
    const std::vector<float> got = program.read(parent);
    for (int n = 0; n < 2; ++n)
      for (int c = 0; c < 5; ++c)
        for (int i = 0; i < 32; ++i) {
          const float want = c >= 1 && c < 4 ? values[size_t((n * 3 + c - 1) * 32 + i)] : -1.0f;
          ASSERT_EQ(got[size_t((n * 5 + c) * 32 + i)], want) << "wide " << wide << ", item " << n << ", channel " << c;
        }
  }
}

// pose-voflowres.md section 1: [flow with mask > 0 pixels zeroed, 1 - mask, intrinsics], each
// producer writing its channel slice of the 5-channel input.
TEST_F(GpuTest, EltwisePoseInputAssembly) {
  const FixtureCase c = load_case("eltwise_pose", "pose_input_assembly");
  const rt::Shape fs = c.shape("flow"), ms = c.shape("mask"), is = c.shape("intrinsic"), ys = c.shape("expected");
  rt::Program program(context(), "eltwise_pose");
  rt::Tensor flow = program.persistent(fs, "flow");
  rt::Tensor mask = program.persistent(ms, "mask");
  rt::Tensor intr = program.persistent(is, "intrinsic");
  GuardedOutput out = guarded_output(program, ys, "pose_input");
  rt::ops::zero_where_mask(program, "masked_flow", flow, mask, out.view.channels(0, 2));
  rt::ops::one_minus(program, "static", mask, out.view.channels(2, 1));
  rt::ops::copy(program, "intrinsics", intr, out.view.channels(3, 2));
  program.finalize();
  program.write(flow, c.floats("flow"));
  program.write(mask, c.floats("mask"));
  program.write(intr, c.floats("intrinsic"));
  plant_sentinels(program, out);
  program.run();
  expect_close(read_checked(program, out), c.floats("expected"), 0.0, "pose_input_assembly");
}

TEST_F(GpuTest, EltwiseRejectsWrongShapes) {
  using rt::ops::EltwiseOp;
  rt::Program program(context(), "eltwise_shapes");
  rt::Tensor x = program.persistent({2, 3, 5, 7}, "x");
  rt::Tensor y = program.persistent({2, 3, 5, 7}, "y");
  rt::Tensor y_wrong = program.persistent({2, 3, 5, 6}, "y_wrong");
  EXPECT_THROW(rt::ops::copy(program, "copy", x, y_wrong), rt::RuntimeError);
  rt::Tensor b2 = program.persistent({2, 2, 5, 7}, "b2");  // neither 3 nor 1 channels
  EXPECT_THROW(rt::ops::add(program, "add", x, b2, y), rt::RuntimeError);
  rt::Tensor b_hw = program.persistent({2, 1, 5, 6}, "b_hw");
  EXPECT_THROW(rt::ops::mul(program, "mul", x, b_hw, y), rt::RuntimeError);
  rt::Tensor b_n = program.persistent({3, 1, 5, 7}, "b_n");
  EXPECT_THROW(rt::ops::zero_where_mask(program, "mask", x, b_n, y), rt::RuntimeError);
  EXPECT_THROW(rt::ops::eltwise(program, "add", EltwiseOp::Add, x, y), rt::RuntimeError);  // no operand
  rt::Tensor b1 = program.persistent({1, 1, 5, 7}, "b1");
  EXPECT_THROW(rt::ops::eltwise(program, "exp", EltwiseOp::Exp, x, y, &b1), rt::RuntimeError);  // extra operand
  EXPECT_THROW(rt::ops::clamp(program, "clamp", x, 1.0f, -1.0f, y), rt::RuntimeError);
  EXPECT_NO_THROW(rt::ops::add(program, "add", x, b1, y));
}

}  // namespace
}  // namespace dytanvo::test
