// ConvPlanner's shared Winograd input transform over a dense block: the convolutions must give
// bit for bit what each gives with its own transform (the same per-channel transforms and the
// same GEMM sums), while each channel is transformed once; a Winograd convolution of another
// tensor in between must make the next one transform again, not read a clobbered transform.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <optional>
#include <random>
#include <string>

#include "dytanvo/nn/conv_planner.h"
#include "runtime/weights/safetensors.h"
#include "support/test_support.h"

namespace dytanvo::test {
namespace {

// Dense block as in PWC-DC: D = [dense1 out (64), dense0 out (64), x (65)]; dense0 reads x,
// dense1 reads [dense0, x], last reads all of D, and so does `predict` (2 outputs, loaded like
// dense0). `other` is a 64->64 layer on another tensor.
constexpr int kX = 65, kGrowth = 64, kD = kX + 2 * kGrowth;

struct Layer {
  const char* key;
  int cin, cout;
};
constexpr Layer kLayers[] = {
    {"dense0", kX, kGrowth}, {"dense1", kX + kGrowth, kGrowth}, {"last", kD, kGrowth}, {"other", kGrowth, kGrowth},
    {"predict", kD, 2}};

std::vector<float> random_floats(size_t n, float scale, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(-scale, scale);
  std::vector<float> v(n);
  for (auto& x : v) x = u(rng);
  return v;
}

// Random 3x3 weights and biases for kLayers, as a safetensors file.
weights::WeightStore random_weights(const std::filesystem::path& path) {
  std::mt19937 rng(7);
  std::vector<std::vector<float>> data;
  std::vector<weights::TensorToWrite> tensors;
  for (const auto& l : kLayers) {
    data.push_back(random_floats(size_t(l.cout) * l.cin * 9, 1.0f / std::sqrt(9.0f * l.cin), rng));
    data.push_back(random_floats(size_t(l.cout), 0.1f, rng));
  }
  for (size_t i = 0; i < std::size(kLayers); ++i) {
    const auto& l = kLayers[i];
    tensors.push_back({std::string(l.key) + ".weight", weights::DType::F32, {l.cout, l.cin, 3, 3},
                       std::as_bytes(std::span<const float>(data[2 * i]))});
    tensors.push_back({std::string(l.key) + ".bias", weights::DType::F32, {l.cout},
                       std::as_bytes(std::span<const float>(data[2 * i + 1]))});
  }
  weights::write_safetensors(path, tensors, {});
  return weights::WeightStore::open(path);
}

struct Outputs {
  std::vector<float> d, last, predict, other;
  int transformed_channels = 0;  // summed over the input-transform dispatches
};

// A map size, and the Winograd tile forced on every layer (DYTANVO_WINOGRAD_TILE), or 0.
struct MapCase {
  int size, forced_tile;
};

// Records dense0, dense1, (other,) last, predict on a size x size map, sharing the transform
// when asked.
Outputs run_block(rt::Context& ctx, const weights::WeightStore& store, MapCase map, bool share, bool interrupt) {
  const int size = map.size;
  rt::Program program(ctx, "dense_block");
  std::optional<rt::ScopedTuning> forced;
  if (map.forced_tile) forced.emplace(ctx, "DYTANVO_WINOGRAD_TILE", std::to_string(map.forced_tile));
  ConvPlanner convs(program);
  ConvLayer layers[std::size(kLayers)];
  // The block's layers as readers of a shared transform, `other` on its own.
  for (size_t i = 0; i < 3; ++i) layers[i] = convs.load_shared(store, kLayers[i].key, size, size);
  layers[3] = convs.load(store, kLayers[3].key, size, size);
  layers[4] = convs.load_like(store, "predict", size, size, layers[0]);
  // 16x16 maps get F(2x2,3x3) (F(4x4,3x3) on CPU drivers), 32x32 F(4x4,3x3), and 132x132
  // F(6x6,3x3) where the transform is shared or its positions are interleaved (conv_planner.cpp).
  const bool interleaved = rt::ops::winograd_position_group(ctx) > 1;
  const int small_tile = ctx.info().is_cpu() ? 4 : 2;
  for (size_t i = 0; i < std::size(layers); ++i) {
    const auto& l = layers[i];
    EXPECT_TRUE(l.winograd.has_value()) << "the test wants Winograd layers";
    if (l.winograd) {
      const bool shared = i != 3;
      const int chosen = size >= 132 ? (shared || interleaved ? 6 : 4) : size >= 32 ? 4 : small_tile;
      EXPECT_EQ(l.winograd->tile, map.forced_tile ? map.forced_tile : chosen) << kLayers[i].key;
    }
  }

  rt::Tensor d = program.persistent({1, kD, size, size}, "d");
  rt::Tensor last = program.persistent({1, kGrowth, size, size}, "last");
  rt::Tensor other_in = program.persistent({1, kGrowth, size, size}, "other_in");
  rt::Tensor other = program.persistent({1, kGrowth, size, size}, "other");
  rt::Tensor predict = program.persistent({1, 2, size, size}, "predict");
  const rt::ops::Epilogue leaky{rt::ops::Activation::LeakyReLU, 0.1f};
  if (share) convs.share_input_transform(d, 0);
  convs.record("dense0", d.channels(2 * kGrowth, kX), layers[0], d.channels(kGrowth, kGrowth), leaky);
  convs.record("dense1", d.channels(kGrowth, kX + kGrowth), layers[1], d.channels(0, kGrowth), leaky);
  if (interrupt) convs.record("other", other_in, layers[3], other, leaky);
  convs.record("last", d, layers[2], last, leaky);
  convs.record("predict", d, layers[4], predict, {});
  convs.end_input_sharing();
  program.finalize();

  std::mt19937 rng(11);
  program.write(d, random_floats(size_t(d.shape().numel()), 1.0f, rng));
  program.write(other_in, random_floats(size_t(other_in.shape().numel()), 1.0f, rng));
  program.run();
  Outputs out{program.read(d), program.read(last), program.read(predict),
              interrupt ? program.read(other) : std::vector<float>{}};
  for (const auto& dispatch : program.dispatches())
    if (dispatch.shader.starts_with("winograd_input")) out.transformed_channels += int(dispatch.push.at(4));
  return out;
}

std::string case_name(MapCase map) {
  return "map" + std::to_string(map.size) + (map.forced_tile ? "_f" + std::to_string(map.forced_tile) : "");
}

class ConvPlannerSharing : public GpuTest, public ::testing::WithParamInterface<MapCase> {
 protected:
  std::filesystem::path weights_path() const {
    return std::filesystem::temp_directory_path() / ("dytanvo_conv_loader_" + case_name(GetParam()) + ".safetensors");
  }
};

TEST_P(ConvPlannerSharing, TransformsEachChannelOnceWithIdenticalResults) {
  const auto store = random_weights(weights_path());
  const Outputs alone = run_block(context(), store, GetParam(), false, false);
  const Outputs shared = run_block(context(), store, GetParam(), true, false);
  EXPECT_EQ(alone.transformed_channels, kX + (kX + kGrowth) + kD + kD);
  EXPECT_EQ(shared.transformed_channels, kD);
  EXPECT_EQ(shared.d, alone.d);
  EXPECT_EQ(shared.last, alone.last);
  EXPECT_EQ(shared.predict, alone.predict);
  std::filesystem::remove(weights_path());
}

TEST_P(ConvPlannerSharing, TransformsAgainAfterAnotherWinogradConvolution) {
  const auto store = random_weights(weights_path());
  const Outputs alone = run_block(context(), store, GetParam(), false, true);
  const Outputs shared = run_block(context(), store, GetParam(), true, true);
  // dense0 and dense1 share; `other` overwrites the scratch, so `last` transforms all of D.
  EXPECT_EQ(shared.transformed_channels, kX + kGrowth + kGrowth + kD);
  EXPECT_EQ(shared.d, alone.d);
  EXPECT_EQ(shared.last, alone.last);
  EXPECT_EQ(shared.predict, alone.predict);
  EXPECT_EQ(shared.other, alone.other);
  std::filesystem::remove(weights_path());
}

// map16_f2 keeps F(2x2,3x3) covered where the device would choose F(4x4,3x3).
INSTANTIATE_TEST_SUITE_P(MapSizes, ConvPlannerSharing,
                         ::testing::Values(MapCase{16, 0}, MapCase{16, 2}, MapCase{32, 0}, MapCase{132, 0}),
                         [](const auto& info) { return case_name(info.param); });

// A 3x3 layer with its own input transform, zero weights (the choice depends on shapes only).
int chosen_tile(rt::Context& ctx, int cin, int cout, int h, int w) {
  rt::Program program(ctx, "tile_choice");
  ConvPlanner convs(program);
  HostConv conv{"layer", cout, cin, 3, 3, std::vector<float>(size_t(cout) * cin * 9), std::vector<float>(size_t(cout))};
  const ConvLayer layer = convs.load(conv, h, w, 1, 1, 1);
  return layer.winograd ? layer.winograd->tile : 0;
}

// Where the positions are interleaved F(4x4,3x3) layers take F(6x6,3x3) when its lane work is
// lower, except those whose F(6x6) weights would outgrow F(4x4)'s by more than their transformed
// input and by 6 MiB or more (conv_planner.cpp, f6_weights_dominate).
TEST_F(GpuTest, PlannerKeepsF4WhereF6WeightsWouldDominate) {
  if (rt::ops::winograd_position_group(context()) == 1 || !context().tuning().winograd)
    GTEST_SKIP() << "F(6x6,3x3) is chosen for own-input layers only with interleaved positions";
  // MiDaS's layer3_rn at 448x576: 28 MiB more weights for 7.5 MiB of transformed input.
  EXPECT_EQ(chosen_tile(context(), 1024, 256, 28, 36), 4);
  // refinenet3's convolutions there: 7 MiB more for 1.9 MiB.
  EXPECT_EQ(chosen_tile(context(), 256, 256, 28, 36), 4);
  // The same layer on refinenet1's 112x144 map: 28.5 MiB of input outweighs the 7 MiB.
  EXPECT_EQ(chosen_tile(context(), 256, 256, 112, 144), 6);
  // A VCN layer at 18x24: its weights outgrow its input, but by 1.75 MiB only.
  EXPECT_EQ(chosen_tile(context(), 128, 128, 18, 24), 6);
}

}  // namespace
}  // namespace dytanvo::test
