// The network builder's BatchNorm folding (conv + BN(eval) -> one convolution with a bias) against
// PyTorch running the two ops unfolded, on the direct and the Winograd paths, and its refusals.
#include <gtest/gtest.h>

#include <string>

#include "dytanvo/nn/layer_weights.h"
#include "dytanvo/nn/network_builder.h"
#include "runtime/weights/weight_store.h"
#include "support/test_support.h"

namespace dytanvo::test {
namespace {

constexpr double kRtol = 1e-5;  // as the convolution fixtures: folding changes rounding only

class BatchNormFoldTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

std::string case_path(const std::string& name) {
  return std::string(DYTANVO_FIXTURE_DIR) + "/conv_bn/" + name + ".safetensors";
}

TEST_P(BatchNormFoldTest, MatchesConvThenBatchNormInPyTorch) {
  const FixtureCase c = load_case("conv_bn", GetParam());
  const auto store = weights::WeightStore::open(case_path(GetParam()));
  const rt::Shape xs = c.shape("x"), ys = c.shape("expected");
  const int stride = c.params["stride"], pad = c.params["pad"], dilation = c.params["dilation"];
  rt::Program program(context(), "conv_bn");
  NetworkBuilder nn(program, false);
  const ConvLayer layer =
      nn.convs().load_with_batchnorm(store, "conv", "bn", ys.h, ys.w, stride, pad, dilation);
  if (GetParam().rfind("wide_", 0) == 0 && context().tuning().winograd) {
    EXPECT_TRUE(layer.winograd.has_value()) << "the case is meant for the Winograd path";
  }
  rt::Tensor x = program.persistent(xs, "x");
  GuardedOutput out = guarded_output(program, ys, "y");
  nn.conv("conv_bn", x, layer, out.view, {fixture_activation(c.params["act"]), c.params["slope"]});
  program.finalize();
  program.write(x, c.floats("x"));
  plant_sentinels(program, out);
  program.run();
  expect_close(read_checked(program, out), c.floats("expected"), kRtol, GetParam());
  EXPECT_GT(nn.macs(), 0.0);
}

INSTANTIATE_TEST_SUITE_P(Fixtures, BatchNormFoldTest, ::testing::ValuesIn(case_names("conv_bn")),
                         [](const auto& info) { return info.param; });

// The fold itself on two channels with known numbers: w' = w s, b' = (b - mean) s + beta.
TEST(BatchNormFold, ScalesWeightsAndShiftsBias) {
  HostConv conv{"c", 2, 1, 1, 1, {2.0f, -1.0f}, {0.5f, 0.0f}};
  const float gamma[] = {3.0f, 1.0f}, beta[] = {0.25f, -1.0f}, mean[] = {1.5f, 2.0f}, var[] = {4.0f - 1e-5f, 0.25f - 1e-5f};
  const HostConv f = fold_batchnorm(conv, {gamma, beta, mean, var});
  EXPECT_FLOAT_EQ(f.weight[0], 2.0f * 1.5f);
  EXPECT_FLOAT_EQ(f.weight[1], -1.0f * 2.0f);
  EXPECT_FLOAT_EQ(f.bias[0], (0.5f - 1.5f) * 1.5f + 0.25f);
  EXPECT_FLOAT_EQ(f.bias[1], (0.0f - 2.0f) * 2.0f - 1.0f);
  conv.bias.clear();  // a convolution without bias gets one
  EXPECT_EQ(fold_batchnorm(conv, {gamma, beta, mean, var}).bias.size(), 2u);
}

TEST(BatchNormFold, RefusesStatisticsOfAnotherWidth) {
  const auto store = weights::WeightStore::open(case_path("cbr_3x3_no_bias_leaky"));
  try {
    (void)read_batchnorm(store, "bn", 23);
    FAIL() << "expected a WeightError";
  } catch (const weights::WeightError& e) {
    EXPECT_NE(std::string(e.what()).find("bn.weight"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("expected [23]"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)read_batchnorm(store, "missing_bn", 24), weights::WeightError);
}

}  // namespace
}  // namespace dytanvo::test
