// conv2d against PyTorch's F.conv2d (fixtures from gen_conv2d.py).
// Tolerance: 1e-5 of the output's largest magnitude (float32 reordering of the K-long sums).
#include "runtime/ops/conv2d.h"
#include "runtime/ops/winograd.h"

#include <cstring>
#include <functional>
#include <optional>
#include <tuple>

#include "runtime/error.h"

#include "support/test_support.h"

namespace dytanvo::test {
namespace {

constexpr double kRtol = 1e-5;

class Conv2dTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

rt::ops::Conv2dGeometry geometry_of(const nlohmann::json& p) {
  return {p["kernel"][0], p["kernel"][1], p["stride"][0], p["stride"][1], p["pad"][0],
          p["pad"][1],    p["dilation"][0], p["dilation"][1], p["groups"]};
}

// Records `record(program, x, out, epilogue, residual)` for a fixture, with guarded output and
// the fixture's inputs, runs it and compares with PyTorch: shared by the direct and Winograd paths.
using RecordConv = std::function<void(rt::Program&, const rt::Tensor&, const rt::Tensor&, rt::ops::Epilogue,
                                      const rt::Tensor*)>;

void check_conv_case(const FixtureCase& c, rt::Program& program, const RecordConv& record, const std::string& what,
                     double rtol = kRtol) {
  const auto& p = c.params;
  const rt::Shape xs = c.shape("x"), ys = c.shape("expected");
  rt::Tensor x = program.persistent(xs, "x");
  rt::Tensor residual;
  if (c.has("residual")) residual = program.persistent(ys, "residual");
  GuardedOutput out = guarded_output(program, ys, "y", p["slice_before"], p["slice_after"]);
  record(program, x, out.view, {fixture_activation(p["act"]), p["slope"]}, residual.valid() ? &residual : nullptr);
  program.finalize();
  program.write(x, c.floats("x"));
  if (residual.valid()) program.write(residual, c.floats("residual"));
  plant_sentinels(program, out);
  program.run();
  expect_close(read_checked(program, out), c.floats("expected"), rtol, what);
}

std::vector<float> bias_of(const FixtureCase& c) { return c.has("bias") ? c.floats("bias") : std::vector<float>{}; }

// The fixture's layer loaded into `program` for the direct kernel, and the recording of it.
RecordConv direct_conv(rt::Program& program, const FixtureCase& c) {
  auto w = rt::ops::conv2d_weights(program, "conv", c.floats("weight"), bias_of(c), c.shape("weight").n,
                                   c.shape("x").c, geometry_of(c.params));
  return [w](rt::Program& p, const rt::Tensor& x, const rt::Tensor& out, rt::ops::Epilogue e, const rt::Tensor* r) {
    rt::ops::conv2d(p, "conv", x, w, out, e, r);
  };
}

// The same for Winograd F(tile x tile, 3x3), with input-channel chunks of a third of the
// channels so the chunk accumulation is exercised.
// With `layout` in channel quads, the chunks are rounded up to whole quads (a quad input is cut
// on quad boundaries).
RecordConv winograd_conv(rt::Program& program, const FixtureCase& c, int tile, rt::ops::WinogradLayout layout = {}) {
  const rt::Shape xs = c.shape("x");
  int chunk = std::max(1, (xs.c + 2) / 3);
  if (layout.input == rt::ops::ChannelLayout::ChannelQuads) chunk = rt::ops::quad_padded(chunk);
  auto w = rt::ops::winograd_weights(program, "conv", c.floats("weight"), bias_of(c), c.shape("weight").n, xs.c,
                                     chunk, geometry_of(c.params).dil_h, tile);
  auto scratch = rt::ops::make_winograd_scratch(program, rt::ops::winograd_scratch_size(w, xs.h, xs.w));
  return [w, scratch, layout](rt::Program& p, const rt::Tensor& x, const rt::Tensor& out, rt::ops::Epilogue e,
                              const rt::Tensor* r) { rt::ops::conv2d_winograd(p, "conv", x, w, out, scratch, e, r, layout); };
}

TEST_P(Conv2dTest, MatchesPyTorch) {
  const FixtureCase c = load_case("conv2d", GetParam());
  rt::Program program(context(), "conv2d_test");
  check_conv_case(c, program, direct_conv(program, c), GetParam());
}

INSTANTIATE_TEST_SUITE_P(Fixtures, Conv2dTest, ::testing::ValuesIn(case_names("conv2d")),
                         [](const auto& info) { return info.param; });

// The Winograd F(2x2,3x3), F(4x4,3x3) and F(6x6,3x3) paths on every fixture they apply to (3x3, stride 1,
// pad = dilation, batch 1), chunked as winograd_conv does. Same tolerance as the direct convolution. Non-finite inputs are
// excluded: Winograd spreads a NaN/Inf over its output tile by design (see winograd.h).
bool winograd_case(const std::string& name) {
  if (name == "MISSING_FIXTURES") return true;  // keep it, so the suite fails loudly
  if (name == "nan_inf_propagation") return false;
  const FixtureCase c = load_case("conv2d", name);
  return rt::ops::winograd_applies(geometry_of(c.params)) && c.shape("x").n == 1;
}

std::vector<std::string> winograd_cases() {
  std::vector<std::string> names;
  for (const auto& n : case_names("conv2d"))
    if (winograd_case(n)) names.push_back(n);
  return names;
}

class WinogradTest : public GpuTest, public ::testing::WithParamInterface<std::tuple<std::string, int>> {};

TEST_P(WinogradTest, MatchesPyTorch) {
  const auto& [name, tile] = GetParam();
  const FixtureCase c = load_case("conv2d", name);
  rt::Program program(context(), "winograd_test");
  check_conv_case(c, program, winograd_conv(program, c, tile),
                  name + " (Winograd F(" + std::to_string(tile) + "x" + std::to_string(tile) + ",3x3))");
}

INSTANTIATE_TEST_SUITE_P(Fixtures, WinogradTest,
                         ::testing::Combine(::testing::ValuesIn(winograd_cases()), ::testing::Values(2, 4, 6)),
                         [](const auto& info) {
                           return std::get<0>(info.param) + "_F" + std::to_string(std::get<1>(info.param));
                         });

// Into whole, aligned tensors: the output transform then writes each F(4x4,3x3) tile row with
// one 4-wide store and each F(6x6,3x3) row with three 2-wide ones where the width allows (the
// guarded outputs above start off a multiple of 4, which keeps F(4x4) to one store per value).
void check_aligned_output(const std::string& name, int tile) {
  const FixtureCase c = load_case("conv2d", name);
  const rt::Shape ys = c.shape("expected");
  rt::Program program(context(), "winograd_aligned");
  const RecordConv record = winograd_conv(program, c, tile);
  rt::Tensor x = program.persistent(c.shape("x"), "x");
  rt::Tensor y = program.persistent(ys, "y");
  rt::Tensor residual;
  if (c.has("residual")) residual = program.persistent(ys, "residual");
  record(program, x, y, {fixture_activation(c.params["act"]), c.params["slope"]}, residual.valid() ? &residual : nullptr);
  program.finalize();
  program.write(x, c.floats("x"));
  if (residual.valid()) program.write(residual, c.floats("residual"));
  program.run();
  expect_close(program.read(y), c.floats("expected"), kRtol, name + " (Winograd, aligned output)");
}

TEST_P(WinogradTest, AlignedOutputMatchesPyTorch) {
  const auto& [name, tile] = GetParam();
  check_aligned_output(name, tile);
}

// A planar input in a buffer of its own, transformed as one chunk: the input transform reads its
// tile rows through an RGBA view (winograd_input.comp's ROW_TEXELS) from element 0 on (the top
// left tile's row starts before it), and odd_3to5_k3's 189 elements end in a partial texel.
TEST_F(GpuTest, WinogradRowFetchReachesBothEndsOfABuffer) {
  for (const std::string name : {"odd_3to5_k3", "dilation2_6to10"})
    for (const int tile : {2, 4, 6}) {
      const FixtureCase c = load_case("conv2d", name);
      const rt::Shape xs = c.shape("x"), ys = c.shape("expected");
      ASSERT_FALSE(c.has("residual")) << name;
      rt::Program program(context(), "winograd_row_fetch");
      auto w = rt::ops::winograd_weights(program, "conv", c.floats("weight"), bias_of(c), ys.c, xs.c, xs.c,
                                         geometry_of(c.params).dil_h, tile);
      auto scratch = rt::ops::make_winograd_scratch(program, rt::ops::winograd_scratch_size(w, xs.h, xs.w));
      rt::Tensor x = program.dedicated(xs, "x");
      rt::Tensor y = program.persistent(ys, "y");
      rt::ops::conv2d_winograd(program, "conv", x, w, y, scratch, {fixture_activation(c.params["act"]), c.params["slope"]});
      program.finalize();
      program.write(x, c.floats("x"));
      program.run();
      expect_close(program.read(y), c.floats("expected"), kRtol, name + " F" + std::to_string(tile) + " (dedicated input)");
    }
}

// Input, output and residual in channel quads (WinogradLayout: PWC-Net's context network hands
// its activations from one Winograd layer to the next so), on every fixture whose input and
// output channels fill quads, with every dilation: the planar results, reordered.
// False where the fixture's channels do not fill quads.
bool check_quads(const std::string& name, int tile) {
  const FixtureCase c = load_case("conv2d", name);
  const rt::Shape xs = c.shape("x"), ys = c.shape("expected");
  if (xs.c % 4 != 0 || ys.c % 4 != 0) return false;
  rt::Program program(context(), "winograd_quads");
  const rt::ops::WinogradLayout quads{rt::ops::ChannelLayout::ChannelQuads, rt::ops::ChannelLayout::ChannelQuads};
  const RecordConv record = winograd_conv(program, c, tile, quads);
  rt::Tensor x = program.persistent(xs, "x");
  rt::Tensor y = program.persistent(ys, "y");
  rt::Tensor residual;
  if (c.has("residual")) residual = program.persistent(ys, "residual");
  record(program, x, y, {fixture_activation(c.params["act"]), c.params["slope"]}, residual.valid() ? &residual : nullptr);
  program.finalize();
  program.write(x, planar_to_quads(c.floats("x"), xs));
  if (residual.valid()) program.write(residual, planar_to_quads(c.floats("residual"), ys));
  program.run();
  expect_close(quads_to_planar(program.read(y), ys), c.floats("expected"), kRtol, name + " (Winograd, quads in and out)");
  return true;
}

TEST_P(WinogradTest, QuadInputAndOutputMatchPyTorch) {
  const auto& [name, tile] = GetParam();
  if (!check_quads(name, tile)) GTEST_SKIP() << name << ": channels do not fill quads";
}

// The plain store variants, which GPUs run, where the CPU driver here picks the _wide ones
// (runtime/ops/variants.h): every store path of the transforms and the GEMM once more, on the
// small fixtures.
TEST_F(GpuTest, WinogradPlainStoreVariantsMatchPyTorch) {
  rt::ScopedTuning plain(context(), "DYTANVO_WIDE_STORES", "0");
  int quad_cases = 0;
  for (const std::string& name : winograd_cases()) {
    if (name.rfind("pwc_", 0) == 0) continue;
    for (const int tile : {2, 4, 6}) {
      const FixtureCase c = load_case("conv2d", name);
      rt::Program program(context(), "winograd_plain");
      check_conv_case(c, program, winograd_conv(program, c, tile), name + " F" + std::to_string(tile) + " (plain stores)");
      check_aligned_output(name, tile);
      quad_cases += check_quads(name, tile) ? 1 : 0;
    }
  }
  EXPECT_GT(quad_cases, 0);
}

// A quad input must be cut on quad boundaries, and quad outputs need whole quads of channels.
TEST_F(GpuTest, WinogradQuadLayoutsRejectPartialQuads) {
  rt::Program program(context(), "winograd_quads_bad");
  std::vector<float> weight(6 * 6 * 9, 0.01f);
  auto w = rt::ops::winograd_weights(program, "conv", weight, {}, 6, 6, 6, 1, 4);
  auto scratch = rt::ops::make_winograd_scratch(program, rt::ops::winograd_scratch_size(w, 8, 8));
  rt::Tensor x = program.persistent({1, 6, 8, 8}, "x"), y = program.persistent({1, 6, 8, 8}, "y");
  const rt::ops::WinogradLayout quad_input{rt::ops::ChannelLayout::ChannelQuads, rt::ops::ChannelLayout::Planar};
  const rt::ops::WinogradLayout quad_output{rt::ops::ChannelLayout::Planar, rt::ops::ChannelLayout::ChannelQuads};
  EXPECT_THROW(rt::ops::conv2d_winograd(program, "in", x, w, y, scratch, {}, nullptr, quad_input), rt::RuntimeError);
  EXPECT_THROW(rt::ops::conv2d_winograd(program, "out", x, w, y, scratch, {}, nullptr, quad_output), rt::RuntimeError);
}

// Output and residual in channel quads ([n][c/4][h][w][4], conv2d's ChannelLayout::ChannelQuads
// output, which the Winograd GEMMs write), on every fixture whose output channels per group fill
// quads: the planar results, reordered, with bias, residual and each activation.
std::vector<std::string> quad_output_cases() {
  std::vector<std::string> names;
  for (const auto& n : case_names("conv2d")) {
    if (n == "MISSING_FIXTURES") return {n};
    const FixtureCase c = load_case("conv2d", n);
    if ((c.shape("weight").n / int(c.params["groups"])) % 4 == 0) names.push_back(n);
  }
  return names;
}

class Conv2dQuadOutputTest : public GpuTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(Conv2dQuadOutputTest, MatchesPyTorch) {
  const FixtureCase c = load_case("conv2d", GetParam());
  const auto& p = c.params;
  const rt::Shape xs = c.shape("x"), ys = c.shape("expected");
  rt::Program program(context(), "conv2d_quads");
  auto w = rt::ops::conv2d_weights(program, "conv", c.floats("weight"), bias_of(c), ys.c, xs.c, geometry_of(p));
  rt::Tensor x = program.persistent(xs, "x");
  rt::Tensor y = program.persistent(ys, "y");
  rt::Tensor residual;
  if (c.has("residual")) residual = program.persistent(ys, "residual");
  rt::ops::Conv2dLayout layout;
  layout.output = rt::ops::ChannelLayout::ChannelQuads;
  rt::ops::conv2d(program, "conv", x, w, y, {fixture_activation(p["act"]), p["slope"]}, residual.valid() ? &residual : nullptr,
                  layout);
  program.finalize();
  program.write(x, c.floats("x"));
  if (residual.valid()) program.write(residual, planar_to_quads(c.floats("residual"), ys));
  program.run();
  expect_close(quads_to_planar(program.read(y), ys), c.floats("expected"), kRtol, GetParam() + " (quad output)");
}

INSTANTIATE_TEST_SUITE_P(Fixtures, Conv2dQuadOutputTest, ::testing::ValuesIn(quad_output_cases()),
                         [](const auto& info) { return info.param; });

// fp16 storage: input, weights, bias, residual, Winograd scratch and output are rounded to fp16
// (relative error up to 2^-11 each), sums stay fp32. Tolerance: kFp16Rtol of the output's
// largest magnitude; measured worst: 0.93e-3 direct, 1.14e-3 with F(2x2,3x3). The fixture with
// Inf/NaN inputs is left out (its huge finite values do not exist in fp16). F(4x4,3x3) is
// refused in fp16 programs (it measured 1.2-1.7e-2 here).
constexpr double kFp16Rtol = 4e-3;

// (fixture, tile): every fixture with the direct kernel (tile 0), and with F(2x2,3x3) where
// Winograd applies.
std::vector<std::tuple<std::string, int>> fp16_cases() {
  std::vector<std::tuple<std::string, int>> cases;
  for (const auto& n : case_names("conv2d"))
    if (n != "nan_inf_propagation") cases.emplace_back(n, 0);
  for (const auto& n : winograd_cases()) cases.emplace_back(n, 2);
  return cases;
}

class Conv2dFp16Test : public GpuTest, public ::testing::WithParamInterface<std::tuple<std::string, int>> {};

// tile 0: the direct kernel; 2 or 4: Winograd (where it applies).
TEST_P(Conv2dFp16Test, MatchesPyTorch) {
  const auto& [name, tile] = GetParam();
  const FixtureCase c = load_case("conv2d", name);
  rt::Program program(context(), "conv2d_fp16", rt::Element::F16);
  const RecordConv record = tile == 0 ? direct_conv(program, c) : winograd_conv(program, c, tile);
  check_conv_case(c, program, record, name + " (fp16, tile " + std::to_string(tile) + ")", kFp16Rtol);
}

INSTANTIATE_TEST_SUITE_P(Fixtures, Conv2dFp16Test,
                         ::testing::ValuesIn(fp16_cases()),
                         [](const auto& info) {
                           return std::get<0>(info.param) + "_tile" + std::to_string(std::get<1>(info.param));
                         });

TEST_F(GpuTest, WinogradF4AndF6RefusedWithFp16Storage) {
  rt::Program program(context(), "winograd_fp16", rt::Element::F16);
  std::vector<float> weight(4 * 3 * 9, 0.0f);
  EXPECT_THROW(rt::ops::winograd_weights(program, "conv", weight, {}, 4, 3, 3, 1, 4), rt::RuntimeError);
  EXPECT_THROW(rt::ops::winograd_weights(program, "conv", weight, {}, 4, 3, 3, 1, 6), rt::RuntimeError);
  EXPECT_NO_THROW(rt::ops::winograd_weights(program, "conv", weight, {}, 4, 3, 3, 1, 2));
}

TEST_F(GpuTest, WinogradRejectsUnknownTile) {
  rt::Program program(context(), "winograd_tile");
  std::vector<float> weight(4 * 3 * 9, 0.0f);
  EXPECT_THROW(rt::ops::winograd_weights(program, "conv", weight, {}, 4, 3, 3, 1, 3), rt::RuntimeError);
  EXPECT_THROW(rt::ops::winograd_weights(program, "conv", weight, {}, 4, 3, 3, 1, 8), rt::RuntimeError);
}

// Claimed work (Dispatch::claimable, shaders/claimed_work.glsl) on CPU drivers: every replay claims
// the whole grid again (sentinels planted before each run must all be overwritten), and the
// result is bit for bit the plain grid's. Runs `record` twice with and twice without claims;
// returns the claimed and the plain output, or nothing where `claims` says the claimed program
// does not claim what the test is about (plain grids only on this device or configuration).
std::optional<std::pair<std::vector<float>, std::vector<float>>> claimed_and_plain(
    rt::Context& context, const FixtureCase& c, const std::function<RecordConv(rt::Program&)>& record,
    const std::function<bool(const rt::Program&)>& claims) {
  std::vector<float> results[2];
  for (bool claimed : {true, false}) {
    rt::ScopedTuning work(context, "DYTANVO_CLAIMED_WORK", claimed ? "1" : "0");
    rt::Program program(context, "conv2d_claims");
    rt::Tensor x = program.persistent(c.shape("x"), "x");
    GuardedOutput out = guarded_output(program, c.shape("expected"), "y");
    record(program)(program, x, out.view, {fixture_activation(c.params["act"]), c.params["slope"]}, nullptr);
    program.finalize();
    size_t claiming = 0;
    for (size_t i = 0; i < program.dispatch_count(); ++i) claiming += program.claiming_workgroups(i) ? 1 : 0;
    if (claimed && !claims(program)) return std::nullopt;
    if (!claimed) {
      EXPECT_EQ(claiming, 0u) << "DYTANVO_CLAIMED_WORK=0 still claims";
    }
    program.write(x, c.floats("x"));
    for (int run = 0; run < 2; ++run) {
      plant_sentinels(program, out);
      program.run();
      results[claimed ? 0 : 1] = read_checked(program, out);
      expect_close(results[claimed ? 0 : 1], c.floats("expected"), kRtol,
                   std::string(claimed ? "claimed" : "plain") + " run " + std::to_string(run));
    }
  }
  return std::make_pair(results[0], results[1]);
}

void expect_same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)), 0) << "claimed and plain grids differ";
}

// The direct kernel on a 112x160 layer, which needs several persistent workgroups per thread
// (lavapipe's loop limit: one per thread left whole rows unwritten).
TEST_F(GpuTest, Conv2dClaimedWorkgroupsCoverTheGridOnEveryRun) {
  const FixtureCase c = load_case("conv2d", "pwc_conv2_0");
  const auto results = claimed_and_plain(context(), c, [&](rt::Program& p) { return direct_conv(p, c); },
                                         [](const rt::Program& program) {
                                           const uint32_t threads = rt::cpu_driver_threads();
                                           if (program.claiming_workgroups(0) == 0) return false;
                                           EXPECT_EQ(program.claiming_workgroups(0) % threads, 0u);
                                           EXPECT_GT(program.claiming_workgroups(0), threads)
                                               << "one per thread: the loop limit is not exercised";
                                           return true;
                                         });
  if (!results) GTEST_SKIP() << "the device runs plain grids only (not a CPU driver with subgroup ballot, or 1 thread)";
  expect_same_bits(results->first, results->second);
}

// F(6x6,3x3): the transforms' subgroups claim on their own (and the GEMM its workgroups, where it
// runs the shuffle variant).
TEST_F(GpuTest, WinogradClaimedSubgroupsCoverTheGridOnEveryRun) {
  const FixtureCase c = load_case("conv2d", "pwc_conv2_0");
  const auto results = claimed_and_plain(context(), c, [&](rt::Program& p) { return winograd_conv(p, c, 6); },
                                         [](const rt::Program& program) {
                                           bool input = false, output = false;
                                           for (size_t i = 0; i < program.dispatch_count(); ++i) {
                                             const rt::Dispatch& d = program.dispatches()[i];
                                             const bool claims = d.claim_subgroups && program.claiming_workgroups(i) > 0;
                                             input |= claims && d.shader.starts_with("winograd_input");
                                             output |= claims && d.shader.starts_with("winograd_output");
                                           }
                                           return input && output;
                                         });
  if (!results) GTEST_SKIP() << "the transforms run plain grids here (not a CPU driver with subgroup ballot and 64-bit "
                                "stores, 1 thread, or positions in odd sets)";
  expect_same_bits(results->first, results->second);
}

TEST_F(GpuTest, Conv2dRejectsWrongShapes) {
  rt::Program program(context(), "conv2d_shapes");
  std::vector<float> weight(4 * 3 * 9, 0.0f);
  auto w = rt::ops::conv2d_weights(program, "conv", weight, {}, 4, 3, rt::ops::Conv2dGeometry::square(3, 1, 1));
  rt::Tensor x = program.persistent({1, 2, 5, 5}, "x");
  rt::Tensor y = program.persistent({1, 4, 5, 5}, "y");
  EXPECT_THROW(rt::ops::conv2d(program, "conv", x, w, y), rt::RuntimeError);
  rt::Tensor x3 = program.persistent({1, 3, 5, 5}, "x3");
  rt::Tensor wrong = program.persistent({1, 4, 4, 5}, "wrong");
  EXPECT_THROW(rt::ops::conv2d(program, "conv", x3, w, wrong), rt::RuntimeError);
  EXPECT_THROW(rt::ops::conv2d_weights(program, "bad", weight, {}, 4, 3, rt::ops::Conv2dGeometry::square(3, 1, 1, 1, 2)),
               rt::RuntimeError);
  // Channel-quad output: only with output channels per group in multiples of 4.
  rt::Tensor y6 = program.persistent({1, 6, 5, 5}, "y6");
  std::vector<float> six(6 * 3 * 9, 0.0f);
  auto w6 = rt::ops::conv2d_weights(program, "six", six, {}, 6, 3, rt::ops::Conv2dGeometry::square(3, 1, 1));
  EXPECT_THROW(rt::ops::conv2d(program, "six", x3, w6, y6, {}, nullptr, {.output = rt::ops::ChannelLayout::ChannelQuads}),
               rt::RuntimeError);
  EXPECT_THROW(rt::ops::conv2d(program, "conv", x3, w, y6.channels(1, 4), {}, nullptr,
                               {.output = rt::ops::ChannelLayout::ChannelQuads}),
               rt::RuntimeError);
  // Channel quads: only without padding and with a multiple of 4 input channels.
  EXPECT_THROW(rt::ops::conv2d(program, "conv", x3, w, y, {}, nullptr, {rt::ops::ChannelLayout::ChannelQuads}),
               rt::RuntimeError);
  std::vector<float> pointwise(4 * 3, 0.0f);
  auto w1 = rt::ops::conv2d_weights(program, "pw", pointwise, {}, 4, 3, rt::ops::Conv2dGeometry::square(1));
  EXPECT_THROW(rt::ops::conv2d(program, "pw", x3, w1, y, {}, nullptr, {rt::ops::ChannelLayout::ChannelQuads}),
               rt::RuntimeError);
  // Group stride: at least the channels per group, and the input spans exactly the groups.
  std::vector<float> grouped(4 * 2 * 9, 0.0f);
  auto w2 = rt::ops::conv2d_weights(program, "grouped", grouped, {}, 4, 4, rt::ops::Conv2dGeometry::square(3, 1, 1, 1, 2));
  rt::Tensor x5 = program.persistent({1, 5, 5, 5}, "x5");
  EXPECT_THROW(rt::ops::conv2d(program, "grouped", x5, w2, y, {}, nullptr, {rt::ops::ChannelLayout::Planar, 1}),
               rt::RuntimeError);
  EXPECT_THROW(rt::ops::conv2d(program, "grouped", x5, w2, y, {}, nullptr, {rt::ops::ChannelLayout::Planar, 2}),
               rt::RuntimeError);
  EXPECT_NO_THROW(rt::ops::conv2d(program, "grouped", x5, w2, y, {}, nullptr, {rt::ops::ChannelLayout::Planar, 3}));
}

// Groups interleaved texel by texel in sets of 2 or 4 (a Winograd transform's positions): each
// group's 1x1 convolution reads its own channels, against a reference on the host, and writes a
// planar output, or a channel-quad one interleaved alike. Eight groups of 8 channels, 12 apart,
// so two or four sets and the group stride are exercised.
TEST_F(GpuTest, Conv2dReadsInterleavedGroups) {
  constexpr int kGroups = 8, kCin = 8, kCout = 8, kStride = 12, kH = 3, kW = 5, kPixels = kH * kW;
  // The texel of `quad` at `pixel` in group g, `quads` quads per group.
  auto texel_of = [](int set, int g, int quads, int quad, int pixel) {
    return size_t(g - g % set) * quads * kPixels + size_t(set) * (quad * kPixels + pixel) + g % set;
  };
  std::vector<float> weight(kGroups * kCout * kCin);
  for (size_t i = 0; i < weight.size(); ++i) weight[i] = float((i * 7919) % 23) / 11.0f - 1.0f;
  auto value = [](int g, int c, int pixel) { return float((g * 131 + c * 17 + pixel * 5) % 29) / 7.0f - 2.0f; };
  std::vector<float> expected(kGroups * kCout * kPixels, 0.0f);
  for (int g = 0; g < kGroups; ++g)
    for (int o = 0; o < kCout; ++o)
      for (int pixel = 0; pixel < kPixels; ++pixel) {
        double sum = 0;
        for (int c = 0; c < kCin; ++c) sum += double(weight[(g * kCout + o) * kCin + c]) * value(g, c, pixel);
        expected[(g * kCout + o) * kPixels + pixel] = float(sum);
      }
  for (int set : {2, 4}) {
    rt::Program program(context(), "conv2d_interleaved");
    auto w = rt::ops::conv2d_weights(program, "conv", weight, {}, kGroups * kCout, kGroups * kCin,
                                     rt::ops::Conv2dGeometry::square(1, 1, 0, 1, kGroups));
    const int channels = (kGroups - set) * kStride + set * kCin;
    rt::Tensor x = program.persistent({1, channels, kH, kW}, "x");
    rt::Tensor y = program.persistent({1, kGroups * kCout, kH, kW}, "y");
    rt::Tensor y_quads = program.persistent({1, kGroups * kCout, kH, kW}, "y_quads");
    const auto quads = rt::ops::ChannelLayout::ChannelQuads;
    rt::ops::conv2d(program, "conv", x, w, y, {}, nullptr, {quads, kStride, rt::ops::ChannelLayout::Planar, set});
    rt::ops::conv2d(program, "conv_quads", x, w, y_quads, {}, nullptr, {quads, kStride, quads, set});
    program.finalize();
    std::vector<float> data(size_t(channels) * kPixels, std::nanf(""));  // the gaps must not be read
    for (int g = 0; g < kGroups; ++g)
      for (int c = 0; c < kCin; ++c)
        for (int pixel = 0; pixel < kPixels; ++pixel) {
          data[texel_of(set, g, kStride / 4, c / 4, pixel) * 4 + c % 4] = value(g, c, pixel);
        }
    program.write(x, data);
    program.run();
    expect_close(program.read(y), expected, kRtol, "interleaved in sets of " + std::to_string(set));
    const std::vector<float> got_quads = program.read(y_quads);
    std::vector<float> planar(got_quads.size());
    for (int g = 0; g < kGroups; ++g)
      for (int o = 0; o < kCout; ++o)
        for (int pixel = 0; pixel < kPixels; ++pixel) {
          planar[(g * kCout + o) * kPixels + pixel] = got_quads[texel_of(set, g, kCout / 4, o / 4, pixel) * 4 + o % 4];
        }
    expect_close(planar, expected, kRtol, "interleaved quads in sets of " + std::to_string(set));
  }
}

// Interleaved groups: sets of 1, 2 or 4 dividing the groups, on pointwise channel-quad inputs only.
TEST_F(GpuTest, Conv2dRefusesInterleavesItCannotRead) {
  rt::Program program(context(), "conv2d_interleave_refused");
  auto grouped = [&](int k, int groups) {
    return rt::ops::conv2d_weights(program, "g", std::vector<float>(size_t(8) * 4 * k * k, 0.0f), {}, 8, 4 * groups,
                                   rt::ops::Conv2dGeometry::square(k, 1, 0, 1, groups));
  };
  const auto w1 = grouped(1, 2), w3 = grouped(3, 2);
  rt::Tensor x = program.persistent({1, 8, 5, 5}, "x");
  rt::Tensor y = program.persistent({1, 8, 5, 5}, "y"), y3 = program.persistent({1, 8, 3, 3}, "y3");
  const auto quads = rt::ops::ChannelLayout::ChannelQuads, planar = rt::ops::ChannelLayout::Planar;
  EXPECT_NO_THROW(rt::ops::conv2d(program, "ok", x, w1, y, {}, nullptr, {quads, 4, planar, 2}));
  EXPECT_THROW(rt::ops::conv2d(program, "three", x, w1, y, {}, nullptr, {quads, 4, planar, 3}), rt::RuntimeError);
  EXPECT_THROW(rt::ops::conv2d(program, "four", x, w1, y, {}, nullptr, {quads, 4, planar, 4}), rt::RuntimeError);
  EXPECT_THROW(rt::ops::conv2d(program, "planar", x, w1, y, {}, nullptr, {planar, 4, planar, 2}), rt::RuntimeError);
  EXPECT_THROW(rt::ops::conv2d(program, "3x3", x, w3, y3, {}, nullptr, {quads, 4, planar, 2}), rt::RuntimeError);
}

// DYTANVO_WINOGRAD_INTERLEAVE sets the scratch's position sets, and anything but 1, 2 or 4 is refused.
TEST_F(GpuTest, WinogradInterleaveFromTheEnvironment) {
  rt::Program program(context(), "winograd_interleave");
  const auto w = rt::ops::winograd_weights(program, "conv", std::vector<float>(4 * 4 * 9, 0.0f), {}, 4, 4, 4, 1, 4);
  const auto size = rt::ops::winograd_scratch_size(w, 8, 8);
  {
    rt::ScopedTuning set(context(), "DYTANVO_WINOGRAD_INTERLEAVE", "2");
    EXPECT_EQ(rt::ops::make_winograd_scratch(program, size).position_group, 2);
  }
  EXPECT_THROW(rt::ScopedTuning(context(), "DYTANVO_WINOGRAD_INTERLEAVE", "3"), rt::RuntimeError);
  EXPECT_EQ(rt::ops::make_winograd_scratch(program, size).position_group, rt::ops::winograd_position_group(context()));
  EXPECT_THROW(rt::ops::make_winograd_scratch(program, size, 3), rt::RuntimeError);
}

// A shared Winograd input serves only channel suffixes it can hold, transforms only aligned
// ranges, and is refused when its transform does not fit the scratch.
TEST_F(GpuTest, WinogradSharedInputRefusesWhatItCannotServe) {
  rt::Program program(context(), "winograd_shared");
  rt::Tensor d = program.persistent({1, 13, 6, 6}, "d");
  auto weights = [&](int cin, int tile) {
    return rt::ops::winograd_weights(program, "conv" + std::to_string(cin), std::vector<float>(4 * cin * 9, 0.0f), {},
                                     4, cin, cin, 1, tile);
  };
  const auto w8 = weights(8, 2), w6 = weights(6, 2), w4 = weights(4, 2), w4_f4 = weights(4, 4);
  auto scratch = rt::ops::make_winograd_scratch(program, rt::ops::winograd_scratch_size(w8, 6, 6));
  // The scratch holds 8 channels per position: a shared input from channel 5 fits, from 4 not.
  EXPECT_FALSE(rt::ops::winograd_input(d, 4, 2, 1, scratch).has_value());
  const auto in = rt::ops::winograd_input(d, 5, 2, 1, scratch);
  ASSERT_TRUE(in.has_value());
  int first = -1;
  EXPECT_TRUE(rt::ops::winograd_input_serves(*in, d.channels(9, 4), w4, first));
  EXPECT_EQ(first, 9);
  EXPECT_FALSE(rt::ops::winograd_input_serves(*in, d.channels(7, 6), w6, first));     // not 4 apart from 5
  EXPECT_FALSE(rt::ops::winograd_input_serves(*in, d.channels(9, 3), w4, first));     // not a suffix
  EXPECT_FALSE(rt::ops::winograd_input_serves(*in, d.channels(1, 12), w8, first));    // before `begin`
  EXPECT_FALSE(rt::ops::winograd_input_serves(*in, d.channels(9, 4), w4_f4, first));  // another tile
  EXPECT_THROW(rt::ops::winograd_transform(program, "t", *in, 6, 7), rt::RuntimeError);  // misaligned
  EXPECT_THROW(rt::ops::winograd_transform(program, "t", *in, 5, 2), rt::RuntimeError);  // 2 channels mid-way
  EXPECT_NO_THROW(rt::ops::winograd_transform(program, "t", *in, 9, 4));
  rt::Tensor y = program.persistent({1, 4, 6, 6}, "y");
  EXPECT_THROW(rt::ops::conv2d_winograd_transformed(program, "c", *in, 7, w6, y, scratch), rt::RuntimeError);
  EXPECT_NO_THROW(rt::ops::conv2d_winograd_transformed(program, "c", *in, 9, w4, y, scratch));
}

}  // namespace
}  // namespace dytanvo::test
