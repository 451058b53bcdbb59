// The rigidmask cost-volume ops against PyTorch written from segnet.md §3 (fixtures from
// gen_cost_volume.py): correlation4d, displacement_conv, displacement_resize, flow_regression and
// l2_normalize; and the optical expansion of §4 (gen_affine_expansion.py), each in every variant the device runs (op_check.h), cost volumes starting off a
// texel and on one.
// Tolerances: 1e-5 of the output's largest magnitude (float32 reordering of the C- and 9C-long
// sums, and of the softmax sums); the resize and the normalisation round a few times, 1e-6.
// flow_regression is not run in fp16 storage: its argmax window moves with the rounded scores.
#include <cmath>

#include "runtime/error.h"
#include "runtime/ops/affine_expansion.h"
#include "runtime/ops/correlation4d.h"
#include "runtime/ops/displacement_conv.h"
#include "runtime/ops/displacement_resize.h"
#include "runtime/ops/flow_regression.h"
#include "runtime/ops/l2_normalize.h"

#include "support/op_check.h"

namespace dytanvo::test {
namespace {

constexpr double kRtol = 1e-5;
constexpr double kRtolFp16 = 4e-3;

std::vector<float> bias_of(const FixtureCase& c) { return c.has("bias") ? c.floats("bias") : std::vector<float>{}; }

void check_both_alignments(const FixtureCase& c, OpCheck check, const std::string& what) {
  check_op(c, check, what + " (volume off a texel)");
  check.aligned_volumes = true;
  check_op(c, check, what + " (volume on a texel)");
}

class Correlation4dTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(Correlation4dTest, MatchesPyTorch) {
  const FixtureCase c = load_case("correlation4d", GetParam());
  const rt::Dims wd = c.dims("weight");
  OpCheck check;
  check.inputs = {"f1", "f2"};
  check.outputs = {"expected"};
  check.record = [&](rt::Program& program, const Tensors& in, const Tensors& out) {
    const auto w = rt::ops::correlation4d_weights(program, "proj", c.floats("weight"), bias_of(c), int(wd[0]), int(wd[1]));
    rt::ops::Correlation4dOptions options;
    options.max_displacement = c.params["d"];
    options.epilogue = {fixture_activation(c.params["act"]), 0.1f};
    rt::ops::correlation4d(program, "corr4d", in.at("f1"), in.at("f2"), w, out.at("expected"), options);
  };
  check.rtol = kRtol;
  check.rtol_fp16 = kRtolFp16;
  check_both_alignments(c, check, GetParam());
}

INSTANTIATE_TEST_SUITE_P(Fixtures, Correlation4dTest, ::testing::ValuesIn(case_names("correlation4d")),
                         [](const auto& info) { return info.param; });

class DisplacementConvTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(DisplacementConvTest, MatchesPyTorch) {
  const FixtureCase c = load_case("displacement_conv", GetParam());
  const rt::Dims wd = c.dims("weight");
  OpCheck check;
  check.inputs = {"x"};
  check.outputs = {"expected"};
  check.record = [&](rt::Program& program, const Tensors& in, const Tensors& out) {
    const auto w = rt::ops::displacement_conv_weights(program, "conv_uv", c.floats("weight"), bias_of(c), int(wd[0]),
                                                      int(wd[1]), c.params["k"], c.params["stride"]);
    rt::ops::displacement_conv(program, "conv_uv", in.at("x"), w, out.at("expected"),
                               {fixture_activation(c.params["act"]), 0.1f});
  };
  check.rtol = kRtol;
  check.rtol_fp16 = kRtolFp16;
  check_both_alignments(c, check, GetParam());
}

INSTANTIATE_TEST_SUITE_P(Fixtures, DisplacementConvTest, ::testing::ValuesIn(case_names("displacement_conv")),
                         [](const auto& info) { return info.param; });

class DisplacementResizeTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(DisplacementResizeTest, MatchesPyTorch) {
  const FixtureCase c = load_case("displacement_resize", GetParam());
  const bool add = c.has("add");
  OpCheck check;
  check.inputs = add ? std::vector<std::string>{"x", "add"} : std::vector<std::string>{"x"};
  check.outputs = {"expected"};
  check.record = [&](rt::Program& program, const Tensors& in, const Tensors& out) {
    rt::ops::displacement_resize(program, "resize_uv", in.at("x"), out.at("expected"), add ? &in.at("add") : nullptr);
  };
  check.rtol = 1e-6;
  check.rtol_fp16 = kRtolFp16;
  check_both_alignments(c, check, GetParam());
}

INSTANTIATE_TEST_SUITE_P(Fixtures, DisplacementResizeTest, ::testing::ValuesIn(case_names("displacement_resize")),
                         [](const auto& info) { return info.param; });

class FlowRegressionTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

// Into channel slices of wider hypothesis tensors where the case says so (the level's current
// hypotheses come first, the coarser levels' after them).
TEST_P(FlowRegressionTest, MatchesPyTorch) {
  const FixtureCase c = load_case("flow_regression", GetParam());
  const bool base = c.has("base");
  OpCheck check;
  check.inputs = base ? std::vector<std::string>{"cost", "base"} : std::vector<std::string>{"cost"};
  check.outputs = {"flow", "entropy"};
  const std::pair<int, int> slice{c.params["before"], c.params["after"]};
  check.output_slices = {{"flow", slice}, {"entropy", slice}};
  check.record = [&](rt::Program& program, const Tensors& in, const Tensors& out) {
    rt::ops::FlowRegressionOptions options;
    if (base) options.base = &in.at("base");
    rt::ops::flow_regression(program, "flow_reg", in.at("cost"), out.at("flow"), out.at("entropy"), options);
  };
  check.rtol = kRtol;
  check_op(c, check, GetParam());
}

INSTANTIATE_TEST_SUITE_P(Fixtures, FlowRegressionTest, ::testing::ValuesIn(case_names("flow_regression")),
                         [](const auto& info) { return info.param; });

class L2NormalizeTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(L2NormalizeTest, MatchesPyTorch) {
  const FixtureCase c = load_case("l2_normalize", GetParam());
  OpCheck check;
  check.inputs = {"x"};
  check.outputs = {"expected"};
  check.record = [](rt::Program& program, const Tensors& in, const Tensors& out) {
    rt::ops::l2_normalize(program, "normalize", in.at("x"), out.at("expected"));
  };
  check.rtol = 1e-6;
  check.rtol_fp16 = kRtolFp16;
  check_op(c, check, GetParam());
}

INSTANTIATE_TEST_SUITE_P(Fixtures, L2NormalizeTest, ::testing::ValuesIn(case_names("l2_normalize")),
                         [](const auto& info) { return info.param; });

class AffineExpansionTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

// The 9-term sums of the 2x2 fit round differently: 1e-5 of each output's largest magnitude.
TEST_P(AffineExpansionTest, MatchesPyTorch) {
  const FixtureCase c = load_case("affine_expansion", GetParam());
  OpCheck check;
  check.inputs = {"flow"};
  check.outputs = {"expansion", "error", "neg_log"};
  check.record = [](rt::Program& program, const Tensors& in, const Tensors& out) {
    rt::ops::affine_expansion(program, "affine", in.at("flow"), out.at("expansion"), out.at("error"), out.at("neg_log"));
  };
  check.rtol = kRtol;
  check_op(c, check, GetParam());
}

INSTANTIATE_TEST_SUITE_P(Fixtures, AffineExpansionTest, ::testing::ValuesIn(case_names("affine_expansion")),
                         [](const auto& info) { return info.param; });

// Shapes and sizes the ops cannot take are refused with the tensor named.
TEST_F(GpuTest, CostVolumeOpsRejectWhatTheyCannotTake) {
  rt::Program program(context(), "cost_volume_refusals");
  const std::vector<float> w16(16 * 8, 0.1f), w12x12(12 * 12 * 9, 0.1f);
  EXPECT_THROW(rt::ops::correlation4d_weights(program, "proj", std::vector<float>(6 * 8), {}, 6, 8), rt::RuntimeError);
  EXPECT_THROW(rt::ops::correlation4d_weights(program, "proj", w16, {}, 16, 9), rt::RuntimeError);  // 128 != 144
  const auto proj = rt::ops::correlation4d_weights(program, "proj", w16, {}, 16, 8);
  rt::Tensor f1 = program.persistent({1, 8, 5, 6}, "f1"), f2 = program.persistent({1, 8, 5, 7}, "f2");
  rt::Tensor vol = program.persistent_nd(rt::ops::correlation4d_output_dims(f1.shape(), 16), "vol");
  EXPECT_THROW(rt::ops::correlation4d(program, "corr4d", f1, f2, proj, vol), rt::RuntimeError);  // f2's width
  try {
    rt::ops::correlation4d(program, "corr4d", f1, f1, proj, program.persistent_nd({1, 9, 9, 12, 5, 6}, "small"));
    ADD_FAILURE() << "a volume of the wrong channel count was accepted";
  } catch (const rt::RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find("'small'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(rt::ops::displacement_conv_weights(program, "uv", w12x12, {}, 12, 12, 2, 1), rt::RuntimeError);  // even k
  EXPECT_THROW(rt::ops::displacement_conv_weights(program, "uv", w12x12, {}, 12, 12, 3, 3), rt::RuntimeError);  // stride 3
  const auto uv = rt::ops::displacement_conv_weights(program, "uv", w12x12, {}, 12, 12, 3, 2);
  rt::Tensor x = program.persistent_nd({1, 9, 9, 12, 4, 4}, "x");
  EXPECT_THROW(rt::ops::displacement_conv(program, "uv", x, uv, program.persistent_nd({1, 9, 9, 12, 4, 4}, "y9")),
               rt::RuntimeError);  // stride 2 gives 5 x 5
  EXPECT_THROW(rt::ops::displacement_conv(program, "uv", f1, uv, x), rt::RuntimeError);  // not a volume
  EXPECT_THROW(rt::ops::displacement_resize(program, "resize_uv", x, program.persistent_nd({1, 5, 5, 12, 4, 3}, "r")),
               rt::RuntimeError);  // the pixels differ
  rt::Tensor flow = program.persistent({1, 24, 4, 4}, "flow"), ent = program.persistent({1, 24, 4, 5}, "ent");
  EXPECT_THROW(rt::ops::flow_regression(program, "flow_reg", x, flow, ent), rt::RuntimeError);
  EXPECT_THROW(rt::ops::flow_regression(program, "flow_reg", program.persistent_nd({1, 9, 8, 12, 4, 4}, "oblong"), flow,
                                        flow),
               rt::RuntimeError);
  EXPECT_NO_THROW(rt::ops::flow_regression(program, "flow_reg", x, flow, flow));
  EXPECT_THROW(rt::ops::l2_normalize(program, "normalize", f1, f2), rt::RuntimeError);
}

}  // namespace
}  // namespace dytanvo::test
