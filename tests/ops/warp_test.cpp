// warp against the PyTorch references (PWCDCNet.warp and rigidmask's WarpModule, built from
// matching-pwc.md §5 / segnet.md §3.2 with F.grid_sample; fixtures from gen_warp.py).
// Tolerance: 1e-5 of the output's largest magnitude (the kernel reproduces the reference's
// float32 steps, so in practice it agrees to an ulp); the 0/1 mask must match exactly,
// including at flows constructed to land on the 0.9999 threshold and on the borders.
#include "runtime/ops/warp.h"

#include <map>
#include <string>
#include <utility>

#include "runtime/error.h"

#include "support/op_check.h"

namespace dytanvo::test {
namespace {

constexpr double kRtol = 1e-5;

class WarpTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

// Every variant the device runs (op_check.h); inputs and outputs as channel slices of wider
// tensors where the case says so.
TEST_P(WarpTest, MatchesPyTorch) {
  const FixtureCase c = load_case("warp", GetParam());
  const auto& p = c.params;
  const bool write_mask = p["write_mask"];
  const std::map<std::string, std::pair<int, int>> input_slices = {{"x", {p["x_before"], p["x_after"]}},
                                                                   {"flow", {p["f_before"], p["f_after"]}}};
  OpCheck check;
  check.inputs = {"x", "flow"};
  check.make_input = [&](rt::Program& program, const std::string& name, rt::Shape s) {
    const auto [before, after] = input_slices.at(name);
    return program.persistent({s.n, s.c + before + after, s.h, s.w}, name).channels(before, s.c);
  };
  check.outputs = {"expected"};
  check.output_slices["expected"] = {p["slice_before"], p["slice_after"]};
  if (write_mask) {
    check.outputs.push_back("expected_mask");  // 0/1: any difference exceeds the tolerance
    check.output_slices["expected_mask"] = {1, 0};
  }
  check.record = [&](rt::Program& program, const Tensors& in, const Tensors& out) {
    rt::ops::WarpOptions options;
    options.scale = p["scale"];
    options.mode = p["mode"] == "rigid" ? rt::ops::WarpMode::Rigidmask : rt::ops::WarpMode::Pwc;
    if (write_mask) options.mask_out = &out.at("expected_mask");
    rt::ops::warp(program, "warp", in.at("x"), in.at("flow"), out.at("expected"), options);
  };
  check.rtol = kRtol;  // not in fp16: flows rounded to half move samples across the mask's 0.9999
  check_op(c, check, GetParam());
}

// Without mask_out the mask is not written.
TEST_F(GpuTest, WarpWritesNoMaskUnlessAsked) {
  rt::Program program(context(), "warp_no_mask");
  rt::Tensor x = program.persistent({1, 8, 5, 6}, "x"), flow = program.persistent({1, 2, 5, 6}, "flow");
  rt::Tensor out = program.persistent({1, 8, 5, 6}, "out");
  GuardedOutput mask = guarded_output(program, {1, 1, 5, 6}, "mask", 1, 0);
  rt::ops::warp(program, "warp", x, flow, out);
  program.finalize();
  program.write(x, std::vector<float>(8 * 30, 1.0f));
  program.write(flow, std::vector<float>(2 * 30, 0.5f));
  plant_sentinels(program, mask);
  program.run();
  for (float v : read_checked(program, mask)) EXPECT_EQ(v, kSentinel) << "mask written although not requested";
}

// The same cases with the output in channel quads (the decoder's f2 for the correlation), where
// the channels allow: the same values, bit for bit, in the other layout.
void check_quads(const std::string& name, const std::string& what) {
  const FixtureCase c = load_case("warp", name);
  const auto& p = c.params;
  const rt::Shape xs = c.shape("x");
  rt::Program program(context(), "warp_quads_test");
  rt::Tensor x = program.persistent(xs, "x");
  rt::Tensor flow = program.persistent({xs.n, 2, xs.h, xs.w}, "flow");
  rt::Tensor out = program.persistent(xs, "warped_quads");
  rt::ops::WarpOptions options;
  options.scale = p["scale"];
  options.mode = p["mode"] == "rigid" ? rt::ops::WarpMode::Rigidmask : rt::ops::WarpMode::Pwc;
  options.output = rt::ops::ChannelLayout::ChannelQuads;
  rt::ops::warp(program, "warp", x, flow, out, options);
  program.finalize();
  program.write(x, c.floats("x"));
  program.write(flow, c.floats("flow"));
  program.run();
  expect_close(quads_to_planar(program.read(out), xs), c.floats("expected"), kRtol, name + what);
}

TEST_P(WarpTest, WritesChannelQuads) {
  if (load_case("warp", GetParam()).shape("x").c % 4 != 0) GTEST_SKIP() << "channels do not fill quads";
  check_quads(GetParam(), " (quads)");
}

// The plain store variant, which GPUs run, where the CPU driver here picks the _wide one
// (runtime/ops/variants.h).
TEST_P(WarpTest, WritesChannelQuadsWithPlainStores) {
  if (load_case("warp", GetParam()).shape("x").c % 4 != 0) GTEST_SKIP() << "channels do not fill quads";
  rt::ScopedTuning plain(context(), "DYTANVO_WIDE_STORES", "0");
  check_quads(GetParam(), " (quads, plain stores)");
}

INSTANTIATE_TEST_SUITE_P(Fixtures, WarpTest, ::testing::ValuesIn(case_names("warp")),
                         [](const auto& info) { return info.param; });

TEST_F(GpuTest, WarpRejectsWrongShapes) {
  rt::Program program(context(), "warp_shapes");
  rt::Tensor x = program.persistent({1, 8, 5, 6}, "x");
  rt::Tensor flow = program.persistent({1, 2, 5, 6}, "flow");
  rt::Tensor out = program.persistent({1, 8, 5, 6}, "out");
  EXPECT_NO_THROW(rt::ops::warp(program, "warp", x, flow, out));
  rt::Tensor flow3 = program.persistent({1, 3, 5, 6}, "flow3");
  rt::Tensor flow_hw = program.persistent({1, 2, 6, 5}, "flow_hw");
  rt::Tensor flow_n = program.persistent({2, 2, 5, 6}, "flow_n");
  EXPECT_THROW(rt::ops::warp(program, "warp", x, flow3, out), rt::RuntimeError);
  EXPECT_THROW(rt::ops::warp(program, "warp", x, flow_hw, out), rt::RuntimeError);
  EXPECT_THROW(rt::ops::warp(program, "warp", x, flow_n, out), rt::RuntimeError);
  rt::Tensor out_c = program.persistent({1, 7, 5, 6}, "out_c");
  rt::Tensor out_w = program.persistent({1, 8, 5, 7}, "out_w");
  EXPECT_THROW(rt::ops::warp(program, "warp", x, flow, out_c), rt::RuntimeError);
  EXPECT_THROW(rt::ops::warp(program, "warp", x, flow, out_w), rt::RuntimeError);
  rt::Tensor mask2 = program.persistent({1, 2, 5, 6}, "mask2");
  rt::ops::WarpOptions o;
  o.mask_out = &mask2;
  EXPECT_THROW(rt::ops::warp(program, "warp", x, flow, out, o), rt::RuntimeError);
}

}  // namespace
}  // namespace dytanvo::test
