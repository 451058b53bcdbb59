// correlation against a PyTorch reference written from matching-pwc.md §4 (zero pad + shift +
// mean over channels; fixtures from gen_correlation.py).
// Tolerance: 1e-5 of the output's largest magnitude (float32 reordering of the C-long sums).
// pwc_* cases also report the device time of the dispatch (best of 5 runs).
#include "runtime/ops/correlation.h"

#include <algorithm>
#include <iostream>

#include "runtime/error.h"

#include "support/op_check.h"

namespace dytanvo::test {
namespace {

constexpr double kRtol = 1e-5;

class CorrelationTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

// The fixture from channel views of larger tensors into a guarded output (a view starting off a
// texel), or with `whole_output` into a whole tensor (whose rows of 4 pixels the shader then
// stores at once where the width allows); the PWC-Net shapes timed.
void check_correlation(const std::string& name, const std::string& what, bool whole_output = false) {
  const FixtureCase c = load_case("correlation", name);
  const auto& p = c.params;
  const rt::Shape fs = c.shape("f1"), ys = c.shape("expected");
  const bool timed = name.rfind("pwc_", 0) == 0;
  const int fb = p["f_before"], fa = p["f_after"];

  rt::Program program(context(), "correlation_test");
  rt::Tensor f1 = program.persistent({fs.n, fs.c + fb + fa, fs.h, fs.w}, "f1").channels(fb, fs.c);
  rt::Tensor f2 = program.persistent({fs.n, fs.c + fa, fs.h, fs.w}, "f2").channels(fa, fs.c);
  GuardedOutput out = guarded_output(program, ys, "cost", p["slice_before"], p["slice_after"]);
  rt::Tensor whole = program.persistent(ys, "whole_cost");
  rt::ops::CorrelationOptions options;
  options.max_displacement = p["d"];
  options.epilogue = {fixture_activation(p["act"]), p["slope"]};
  rt::ops::correlation(program, "corr", f1, f2, whole_output ? whole : out.view, options);
  program.finalize(timed);
  program.write(f1, c.floats("f1"));
  program.write(f2, c.floats("f2"));
  plant_sentinels(program, out);
  program.run();
  expect_close(whole_output ? program.read(whole) : read_checked(program, out), c.floats("expected"), kRtol, name + what);
  if (timed) print_best_time(program, "correlation " + name + what + " " + fs.str() + " -> " + ys.str());
}

// Into a guarded channel slice, in every variant the device runs (op_check.h).
TEST_P(CorrelationTest, MatchesPyTorch) {
  const FixtureCase c = load_case("correlation", GetParam());
  const auto& p = c.params;
  const int fb = p["f_before"], fa = p["f_after"];
  OpCheck check;
  check.inputs = {"f1", "f2"};
  check.make_input = [&](rt::Program& program, const std::string& name, rt::Shape s) {
    const int before = name == "f1" ? fb : fa, after = name == "f1" ? fa : 0;
    return program.persistent({s.n, s.c + before + after, s.h, s.w}, name).channels(before, s.c);
  };
  check.outputs = {"expected"};
  check.output_slices["expected"] = {p["slice_before"], p["slice_after"]};
  check.record = [&](rt::Program& program, const Tensors& in, const Tensors& out) {
    rt::ops::CorrelationOptions options;
    options.max_displacement = p["d"];
    options.epilogue = {fixture_activation(p["act"]), p["slope"]};
    rt::ops::correlation(program, "corr", in.at("f1"), in.at("f2"), out.at("expected"), options);
  };
  check.rtol = kRtol;
  check_op(c, check, GetParam());
}

// Whole outputs with the plain store variant, which GPUs run, where the CPU driver here picks the
// _wide one (runtime/ops/variants.h).
TEST_P(CorrelationTest, MatchesPyTorchWithPlainStores) {
  rt::ScopedTuning plain(context(), "DYTANVO_WIDE_STORES", "0");
  check_correlation(GetParam(), " (plain stores, whole output)", true);
}

TEST_P(CorrelationTest, MatchesPyTorchIntoWholeOutput) { check_correlation(GetParam(), " (whole output)", true); }

// The same cases with f2 in channel quads (as the decoder's warp writes it), where C allows.
TEST_P(CorrelationTest, MatchesPyTorchWithF2InQuads) {
  const FixtureCase c = load_case("correlation", GetParam());
  const auto& p = c.params;
  const rt::Shape fs = c.shape("f1"), ys = c.shape("expected");
  if (fs.c % 4 != 0) GTEST_SKIP() << fs.c << " channels do not fill quads";
  rt::Program program(context(), "correlation_quads_test");
  rt::Tensor f1 = program.persistent(fs, "f1");
  rt::Tensor f2 = program.persistent(fs, "f2_quads");
  GuardedOutput out = guarded_output(program, ys, "cost", p["slice_before"], p["slice_after"]);
  rt::ops::CorrelationOptions options;
  options.max_displacement = p["d"];
  options.epilogue = {fixture_activation(p["act"]), p["slope"]};
  options.f2_layout = rt::ops::ChannelLayout::ChannelQuads;
  rt::ops::correlation(program, "corr", f1, f2, out.view, options);
  program.finalize();
  program.write(f1, c.floats("f1"));
  program.write(f2, planar_to_quads(c.floats("f2"), fs));
  plant_sentinels(program, out);
  program.run();
  expect_close(read_checked(program, out), c.floats("expected"), kRtol, GetParam() + " (f2 in quads)");
}

INSTANTIATE_TEST_SUITE_P(Fixtures, CorrelationTest, ::testing::ValuesIn(case_names("correlation")),
                         [](const auto& info) { return info.param; });

TEST_F(GpuTest, CorrelationRejectsWrongShapes) {
  rt::Program program(context(), "correlation_shapes");
  rt::Tensor f1 = program.persistent({1, 8, 5, 6}, "f1");
  rt::Tensor f2 = program.persistent({1, 8, 5, 6}, "f2");
  rt::Tensor good = program.persistent({1, 81, 5, 6}, "good");
  EXPECT_NO_THROW(rt::ops::correlation(program, "corr", f1, f2, good));
  EXPECT_EQ(rt::ops::correlation_output_shape(f1.shape(), 4), (rt::Shape{1, 81, 5, 6}));
  rt::Tensor f2c = program.persistent({1, 7, 5, 6}, "f2c");
  rt::Tensor f2s = program.persistent({1, 8, 5, 7}, "f2s");
  rt::Tensor f2n = program.persistent({2, 8, 5, 6}, "f2n");
  EXPECT_THROW(rt::ops::correlation(program, "corr", f1, f2c, good), rt::RuntimeError);
  EXPECT_THROW(rt::ops::correlation(program, "corr", f1, f2s, good), rt::RuntimeError);
  EXPECT_THROW(rt::ops::correlation(program, "corr", f1, f2n, good), rt::RuntimeError);
  rt::Tensor y49 = program.persistent({1, 49, 5, 6}, "y49");
  rt::Tensor yhw = program.persistent({1, 81, 6, 5}, "yhw");
  EXPECT_THROW(rt::ops::correlation(program, "corr", f1, f2, y49), rt::RuntimeError);
  EXPECT_THROW(rt::ops::correlation(program, "corr", f1, f2, yhw), rt::RuntimeError);
  rt::ops::CorrelationOptions d3;
  d3.max_displacement = 3;
  EXPECT_NO_THROW(rt::ops::correlation(program, "corr3", f1, f2, y49, d3));
  d3.max_displacement = -1;
  EXPECT_THROW(rt::ops::correlation(program, "corr", f1, f2, y49, d3), rt::RuntimeError);
}

}  // namespace
}  // namespace dytanvo::test
