// Shared by the GPU tests: one Context with the validation layer on, fixture loading, guarded
// outputs (sentinels around every output to catch out-of-bounds writes) and comparisons with
// NaN/Inf agreement.
#pragma once

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "runtime/context.h"
#include "runtime/ops/activation.h"
#include "runtime/program.h"
#include "runtime/weights/safetensors.h"

namespace dytanvo::test {

rt::Context& context();

// Fails the test if the validation layer reported anything while it ran.
class GpuTest : public ::testing::Test {
 protected:
  void SetUp() override;
  void TearDown() override;

 private:
  uint64_t messages_before_ = 0;
};

// A fixture's "act" parameter: "relu", "leaky" or anything else for none.
rt::ops::Activation fixture_activation(const std::string& name);

// The float32 tensor `name` of a safetensors file; throws naming `what` (the fixture) and the
// tensor when it is missing or not F32.
std::vector<float> f32_tensor(const weights::SafetensorsFile& file, const std::string& name, const std::string& what);

struct FixtureCase {
  std::string name;
  nlohmann::json params;
  weights::SafetensorsFile file;
  bool has(const std::string& tensor) const { return file.find(tensor) != nullptr; }
  std::vector<float> floats(const std::string& tensor) const;
  rt::Shape shape(const std::string& tensor) const;  // 1-4 dims, right-aligned into NCHW
  rt::Dims dims(const std::string& tensor) const;    // any rank 1-6, as stored
};

std::vector<std::string> case_names(const std::string& op);
FixtureCase load_case(const std::string& op, const std::string& name);

// An output view with sentinel-filled guard elements before and after it and, optionally,
// extra channels around it (so the op writes a channel slice of a larger tensor).
struct GuardedOutput {
  rt::Tensor block;   // the whole persistent slot
  rt::Tensor parent;  // [n, before + c + after, h, w]
  rt::Tensor view;    // what the op writes
  int before = 0;
};
constexpr float kSentinel = -7.77e33f;
constexpr float kSentinelF16 = -31328.0f;  // exactly representable in fp16 (kSentinel would be -Inf)
constexpr int kGuard = 67;
GuardedOutput guarded_output(rt::Program& program, rt::Shape shape, const std::string& name, int channels_before = 0,
                             int channels_after = 0);
// A dense tensor of any rank (a cost volume) `guard` sentinel elements into its block, which
// the op then either starts off a texel (kGuard) or on one (a multiple of 4).
GuardedOutput guarded_volume(rt::Program& program, const rt::Dims& dims, const std::string& name, int guard = kGuard);
void plant_sentinels(rt::Program& program, const GuardedOutput& out);
// Reads the view back and checks that every other element of the block still holds the sentinel.
std::vector<float> read_checked(rt::Program& program, const GuardedOutput& out);

// Prints the best of five timed runs of `program` (informational only: speed is measured in
// bench/, never asserted in tests). The program must be finalized with timestamps.
void print_best_time(rt::Program& program, const std::string& label);

// NCHW values of `shape` to and from channel quads, [n][c/4][h][w][4] (c a multiple of 4):
// the layout of ChannelLayout::ChannelQuads.
std::vector<float> planar_to_quads(const std::vector<float>& planar, rt::Shape shape);
std::vector<float> quads_to_planar(const std::vector<float>& quads, rt::Shape shape);
// A tensor's values in NCHW order whatever its layout (Tensor::layout), and written from them.
std::vector<float> read_planar(rt::Program& program, const rt::Tensor& t);
void write_planar(rt::Program& program, const rt::Tensor& t, const std::vector<float>& planar);

// Per element |gpu - ref| <= rtol * max|ref| (relative to the tensor's largest finite magnitude),
// and NaN / +Inf / -Inf in exactly the same places.
void expect_close(const std::vector<float>& gpu, const std::vector<float>& ref, double rtol, const std::string& what);

}  // namespace dytanvo::test
