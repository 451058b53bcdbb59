// warp against the PyTorch references (PWCDCNet.warp and rigidmask's WarpModule, built from
// matching-pwc.md §5 / segnet.md §3.2 with F.grid_sample; fixtures from gen_warp.py).
// Tolerance: 1e-5 of the output's largest magnitude (the kernel reproduces the reference's
// float32 steps, so in practice it agrees to an ulp); the 0/1 mask must match exactly,
// including at flows constructed to land on the 0.9999 threshold and on the borders.
// pwc_* cases also report the device time of the dispatch (best of 5 runs).
#include "runtime/ops/warp.h"

#include <algorithm>
#include <cmath>
#include <iostream>

#include "runtime/error.h"

#include "support/test_support.h"

namespace dytanvo::test {
namespace {

constexpr double kRtol = 1e-5;

class WarpTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(WarpTest, MatchesPyTorch) {
  const FixtureCase c = load_case("warp", GetParam());
  const auto& p = c.params;
  const rt::Shape xs = c.shape("x"), ms = c.shape("expected_mask");
  const bool timed = GetParam().rfind("pwc_warp", 0) == 0;
  const bool write_mask = p["write_mask"];
  const int xb = p["x_before"], xa = p["x_after"], fb = p["f_before"], fa = p["f_after"];

  rt::Program program(context(), "warp_test");
  rt::Tensor x = program.persistent({xs.n, xs.c + xb + xa, xs.h, xs.w}, "x").channels(xb, xs.c);
  rt::Tensor flow = program.persistent({xs.n, 2 + fb + fa, xs.h, xs.w}, "flow").channels(fb, 2);
  GuardedOutput out = guarded_output(program, xs, "warped", p["slice_before"], p["slice_after"]);
  GuardedOutput mask = guarded_output(program, ms, "mask", 1, 0);
  rt::ops::WarpOptions options;
  options.scale = p["scale"];
  options.mode = p["mode"] == "rigid" ? rt::ops::WarpMode::Rigidmask : rt::ops::WarpMode::Pwc;
  if (write_mask) options.mask_out = &mask.view;
  rt::ops::warp(program, "warp", x, flow, out.view, options);
  program.finalize(timed);
  program.write(x, c.floats("x"));
  program.write(flow, c.floats("flow"));
  plant_sentinels(program, out);
  plant_sentinels(program, mask);
  program.run();
  expect_close(read_checked(program, out), c.floats("expected"), kRtol, GetParam());
  const auto got_mask = read_checked(program, mask);
  if (write_mask) {
    const auto want_mask = c.floats("expected_mask");
    size_t differ = 0;
    for (size_t i = 0; i < want_mask.size(); ++i) {
      const bool same = std::isnan(want_mask[i]) ? std::isnan(got_mask[i]) : got_mask[i] == want_mask[i];
      if (!same && differ++ < 5)
        ADD_FAILURE() << GetParam() << ": mask element " << i << " gpu=" << got_mask[i] << " ref=" << want_mask[i];
    }
    EXPECT_EQ(differ, 0u) << GetParam() << ": mask elements differ";
  } else {
    for (float v : got_mask) EXPECT_EQ(v, kSentinel) << "mask written although not requested";
  }
  if (timed) print_best_time(program, "warp " + GetParam() + " " + xs.str());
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

// The plain store variant, which GPUs run, where the CPU driver here picks the _w64 one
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
