// The op-test matrix itself: every variant the device would otherwise not run is in it, and a
// variant that computes something else is caught (a check that cannot fail checks nothing).
#include <gtest/gtest.h>

#include <algorithm>

#include <gtest/gtest-spi.h>

#include "runtime/ops/correlation.h"
#include "support/op_check.h"

namespace dytanvo::test {
namespace {

bool has(const std::vector<OpVariant>& v, const std::string& name) {
  return std::any_of(v.begin(), v.end(), [&](const OpVariant& x) { return x.name == name; });
}

TEST_F(GpuTest, OpVariantsCoverWhatTheDeviceWouldNotRunByDefault) {
  const auto v = op_variants(context());
  ASSERT_FALSE(v.empty());
  EXPECT_EQ(v[0].name, "default");
  const rt::Tuning& t = context().tuning();
  EXPECT_EQ(has(v, "plain stores"), t.wide_stores);
  EXPECT_EQ(has(v, "plain grid"), t.claimed_work);
  EXPECT_EQ(has(v, "fp16"), context().info().fp16_storage);
  if (context().info().is_cpu()) {
    EXPECT_TRUE(t.wide_stores) << "lavapipe with shaderInt64 and ballot takes the wide stores";
    EXPECT_TRUE(has(v, "no shuffles"));
  }
}

// An op recorded wrongly in one variant (here: the plain-store one correlates f1 with itself)
// fails the check.
TEST_F(GpuTest, OpCheckFailsAVariantThatDiffers) {
  if (!context().tuning().wide_stores) GTEST_SKIP() << "no wide stores on this device";
  const FixtureCase c = load_case("correlation", "pwc_corr6_c196_7x10");
  OpCheck check;
  check.inputs = {"f1", "f2"};
  check.outputs = {"expected"};
  bool recorded_wrong = false;
  check.record = [&](rt::Program& program, const Tensors& in, const Tensors& out) {
    const bool plain = !program.context().tuning().wide_stores;
    recorded_wrong = recorded_wrong || plain;
    rt::ops::CorrelationOptions options;
    options.max_displacement = c.params["d"];
    options.epilogue = {fixture_activation(c.params["act"]), c.params["slope"]};
    rt::ops::correlation(program, "corr", in.at("f1"), plain ? in.at("f1") : in.at("f2"), out.at("expected"), options);
  };
  ::testing::TestPartResultArray failures;
  {
    ::testing::ScopedFakeTestPartResultReporter reporter(
        ::testing::ScopedFakeTestPartResultReporter::INTERCEPT_ONLY_CURRENT_THREAD, &failures);
    check_op(c, check, "correlation");
  }
  EXPECT_TRUE(recorded_wrong);
  EXPECT_GT(failures.size(), 0) << "a wrong variant went unnoticed";
}

}  // namespace
}  // namespace dytanvo::test
