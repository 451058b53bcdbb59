// WeightStore: one float32 view of safetensors and PyTorch files, and the manifest check.
#include "runtime/weights/weight_store.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "runtime/weights/checkpoint.h"
#include "runtime/weights/safetensors.h"
#include "tests/weights/test_util.h"

namespace dytanvo::weights {
namespace {

using test::fixture;
using ::testing::HasSubstr;

std::vector<float> expected_f32(const TensorInfo& t) {
  std::vector<float> out(static_cast<size_t>(t.numel()));
  convert_to_f32(t.dtype, t.bytes, out);
  return out;
}

void expect_matches_expected(const WeightStore& store, const std::string& checkpoint) {
  const auto expected = SafetensorsFile::open(test::expected_for(checkpoint));
  ASSERT_EQ(store.names().size(), expected.tensors().size());
  for (const TensorInfo& e : expected.tensors()) {
    SCOPED_TRACE(e.name);
    const WeightEntry* w = store.find(e.name);
    ASSERT_NE(w, nullptr);
    EXPECT_EQ(w->shape, e.shape);
    const auto want = expected_f32(e);
    ASSERT_EQ(w->data.size(), want.size());
    for (size_t i = 0; i < want.size(); ++i) EXPECT_EQ(w->data[i], want[i]) << i;
  }
}

class StoreOnCheckpoint : public ::testing::TestWithParam<std::string> {};

TEST_P(StoreOnCheckpoint, ValuesAreFloat32OfTheCheckpoint) {
  expect_matches_expected(WeightStore::open(fixture(GetParam())), GetParam());
}

// The expected files are safetensors too: read through the same API, in their source dtypes.
TEST_P(StoreOnCheckpoint, SafetensorsGivesTheSameValues) {
  expect_matches_expected(WeightStore::open(test::expected_for(GetParam())), GetParam());
}

INSTANTIATE_TEST_SUITE_P(Fixtures, StoreOnCheckpoint, ::testing::ValuesIn(test::valid_checkpoints()),
                         [](const auto& info) { return test::stem_of(info.param); });

TEST(WeightStore, FormatIsDetectedByContentNotExtension) {
  test::TempDir dir;
  std::filesystem::copy_file(fixture("small_legacy.pkl"), dir / "weights.safetensors");
  std::filesystem::copy_file(test::expected_for("small_zip.pt"), dir / "weights.pt");
  EXPECT_NE(WeightStore::open(dir / "weights.safetensors").find("conv.0.weight"), nullptr);
  EXPECT_NE(WeightStore::open(dir / "weights.pt").find("conv.0.weight"), nullptr);
}

TEST(WeightStore, StripsModulePrefixAndUnwrapsStateDict) {
  const auto store = WeightStore::open(fixture("nested_legacy.pkl"));
  EXPECT_NE(store.find("bn.running_var"), nullptr);
  EXPECT_EQ(store.find("module.bn.running_var"), nullptr);
  EXPECT_EQ(store.at("mean_R").shape, (std::vector<int64_t>{1, 3}));
  EXPECT_EQ(store.metadata().at("iters"), "7");
}

TEST(WeightStore, PrefixedViewReadsUnderItsOwnNames) {
  const auto store = WeightStore::open(fixture("zoo_zip.pt"));
  const auto nested = store.prefixed("nested.");
  EXPECT_EQ(nested.names(), (std::vector<std::string>{"inner", "deeper.x"}));
  const auto deeper = nested.prefixed("deeper.");
  EXPECT_EQ(deeper.at("x").data.data(), store.at("nested.deeper.x").data.data());
  EXPECT_EQ(deeper.find("inner"), nullptr);
  try {
    deeper.at("y");
    FAIL();
  } catch (const WeightError& e) {
    EXPECT_THAT(e.what(), HasSubstr("zoo_zip.pt: no tensor 'nested.deeper.y'"));
  }
}

TEST(WeightStore, DataOutlivesCopiesOfTheStore) {
  std::span<const float> data;
  {
    const auto store = WeightStore::open(test::expected_for("small_zip.pt"));
    const auto view = store.prefixed("fc.");
    data = view.at("bias").data;
    const auto copy = view;  // views share the file
    EXPECT_EQ(copy.at("bias").data.data(), data.data());
  }
  // (after the last store is gone the span dangles; nothing to test there)
}

TEST(WeightStore, CheckListsEveryProblemInOneError) {
  test::TempDir dir;
  const std::vector<float> good(6, 1.0f), nan{1.0f, std::numeric_limits<float>::quiet_NaN(), INFINITY};
  write_safetensors(dir / "w.safetensors",
                    {{"net.a", DType::F32, {2, 3}, std::as_bytes(std::span(good))},
                     {"net.b", DType::F32, {6}, std::as_bytes(std::span(good))},
                     {"net.c", DType::F32, {3}, std::as_bytes(std::span(nan))},
                     {"net.extra", DType::F32, {3}, std::as_bytes(std::span(nan))}},
                    {});
  const auto store = WeightStore::open(dir / "w.safetensors").prefixed("net.");
  const std::vector<ExpectedTensor> manifest{
      {"a", {2, 3}}, {"b", {2, 3}}, {"c", {3}}, {"d", {4}}, {"e", {5}}, {"optional", {1}, false}};
  const ManifestReport r = store.inspect(manifest);
  EXPECT_EQ(r.missing.size(), 2u);
  EXPECT_EQ(r.unexpected, std::vector<std::string>{"net.extra"});
  try {
    store.check(manifest, "TestNet");
    FAIL();
  } catch (const WeightError& e) {
    const std::string m = e.what();
    EXPECT_THAT(m, HasSubstr("w.safetensors: cannot run TestNet from this file (4 problems)"));
    EXPECT_THAT(m, HasSubstr("missing: net.d [4]"));
    EXPECT_THAT(m, HasSubstr("missing: net.e [5]"));
    EXPECT_THAT(m, HasSubstr("wrong shape: net.b is [6], expected [2,3]"));
    EXPECT_THAT(m, HasSubstr("non-finite: net.c has 2 NaN/Inf values"));
    EXPECT_THAT(m, ::testing::Not(HasSubstr("optional")));
  }
  EXPECT_NO_THROW(store.check({{"a", {2, 3}}}, "TestNet"));
}

TEST(WeightStore, F16AndF64AreConvertedAtLoad) {
  const auto store = WeightStore::open(fixture("zoo_legacy.pkl"));
  EXPECT_EQ(store.at("half").source_dtype, DType::F16);
  EXPECT_EQ(store.at("double").source_dtype, DType::F64);
  EXPECT_EQ(store.at("scalar").data.size(), 1u);
  EXPECT_EQ(store.at("scalar").data[0], 2.5f);
  EXPECT_EQ(store.at("empty").data.size(), 0u);
}

TEST(WeightStore, RefusesUnknownFormatsNamingTheFile) {
  for (const char* file : {"bad_not_a_checkpoint.pt", "bad_empty.pt"}) {
    try {
      WeightStore::open(fixture(file));
      FAIL() << file;
    } catch (const WeightError& e) {
      EXPECT_THAT(e.what(), HasSubstr(file));
    }
  }
}

TEST(Dtype, HalfConversionCoversSpecialValues) {
  EXPECT_EQ(half_to_float(0x3c00), 1.0f);
  EXPECT_EQ(half_to_float(0xc000), -2.0f);
  EXPECT_EQ(half_to_float(0x0001), std::ldexp(1.0f, -24));  // smallest subnormal
  EXPECT_EQ(half_to_float(0x03ff), std::ldexp(1023.0f, -24));
  EXPECT_EQ(half_to_float(0x7bff), 65504.0f);
  EXPECT_TRUE(std::isinf(half_to_float(0x7c00)));
  EXPECT_TRUE(std::isnan(half_to_float(0x7e00)));
  EXPECT_TRUE(std::signbit(half_to_float(0x8000)));
  EXPECT_EQ(bfloat16_to_float(0x3f80), 1.0f);
}

}  // namespace
}  // namespace dytanvo::weights
