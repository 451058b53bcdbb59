// SafetensorsFile on hand-made images: every malformed header is refused with a clear error.
#include "runtime/weights/safetensors.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>

#include "tests/weights/test_util.h"

namespace dytanvo::weights {
namespace {

using ::testing::HasSubstr;

std::vector<std::byte> image(const std::string& header, size_t data_bytes, uint64_t declared_len = UINT64_MAX) {
  const uint64_t len = declared_len == UINT64_MAX ? header.size() : declared_len;
  std::vector<std::byte> out(8 + header.size() + data_bytes, std::byte{0});
  for (int i = 0; i < 8; ++i) out[static_cast<size_t>(i)] = static_cast<std::byte>((len >> (8 * i)) & 0xff);
  std::memcpy(out.data() + 8, header.data(), header.size());
  return out;
}

std::string parse_error(const std::vector<std::byte>& data) {
  try {
    SafetensorsFile::parse(data, "t.safetensors");
  } catch (const WeightError& e) {
    return e.what();
  }
  return "<no error>";
}

TEST(Safetensors, ParsesValidImageInDataOrder) {
  const auto data = image(R"({"b":{"dtype":"F32","shape":[2],"data_offsets":[4,12]},)"
                          R"("a":{"dtype":"F16","shape":[2],"data_offsets":[0,4]},"__metadata__":{"k":"v"}})",
                          12);
  const auto f = SafetensorsFile::parse(data, "t.safetensors");
  ASSERT_EQ(f.tensors().size(), 2u);
  EXPECT_EQ(f.tensors()[0].name, "a");
  EXPECT_EQ(f.tensors()[1].name, "b");
  EXPECT_EQ(f.metadata().at("k"), "v");
  ASSERT_NE(f.find("b"), nullptr);
  EXPECT_EQ(f.find("b")->numel(), 2);
}

TEST(Safetensors, ScalarAndEmptyTensors) {
  const auto data = image(R"({"s":{"dtype":"F32","shape":[],"data_offsets":[0,4]},)"
                          R"("e":{"dtype":"F32","shape":[0,3],"data_offsets":[4,4]}})",
                          4);
  const auto f = SafetensorsFile::parse(data, "t.safetensors");
  EXPECT_EQ(f.find("s")->numel(), 1);
  EXPECT_EQ(f.find("e")->numel(), 0);
}

TEST(Safetensors, RefusesMalformedImages) {
  const std::string ok_entry = R"("a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]})";
  EXPECT_THAT(parse_error({}), HasSubstr("too short"));
  EXPECT_THAT(parse_error(image("{" + ok_entry + "}", 8, 1000)), HasSubstr("exceeds the file size"));
  EXPECT_THAT(parse_error(image("[1,2]", 0)), HasSubstr("not a JSON object"));
  EXPECT_THAT(parse_error(image("{\"a\":", 0)), HasSubstr("not a JSON object"));
  EXPECT_THAT(parse_error(image(R"({"a":{"dtype":"X9","shape":[2],"data_offsets":[0,8]}})", 8)), HasSubstr("unsupported dtype 'X9'"));
  EXPECT_THAT(parse_error(image(R"({"a":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", 8)), HasSubstr("need 12 bytes"));
  EXPECT_THAT(parse_error(image(R"({"a":{"dtype":"F32","shape":[-2],"data_offsets":[0,8]}})", 8)), HasSubstr("non-negative"));
  EXPECT_THAT(parse_error(image(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,80]}})", 8)), HasSubstr("outside the data section"));
  EXPECT_THAT(parse_error(image(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[8,0]}})", 8)), HasSubstr("outside the data section"));
  EXPECT_THAT(parse_error(image(R"({"a":{"dtype":"F32","shape":[4294967296,4294967296,4294967296],"data_offsets":[0,8]}})", 8)),
              HasSubstr("overflows"));
  EXPECT_THAT(parse_error(image(R"({"a":{"dtype":"F32","shape":[2]}})", 8)), HasSubstr("data_offsets"));
  EXPECT_THAT(parse_error(image(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},"__metadata__":{"k":1}})", 8)),
              HasSubstr("not a string"));
  EXPECT_THAT(parse_error(image(R"({"a":7})", 0)), HasSubstr("not an object"));
}

TEST(Safetensors, RefusesOverlapsGapsAndTrailingBytes) {
  EXPECT_THAT(parse_error(image(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                                R"("b":{"dtype":"F32","shape":[2],"data_offsets":[4,12]}})",
                                12)),
              HasSubstr("overlap"));
  EXPECT_THAT(parse_error(image(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})", 8)), HasSubstr("expected 0"));
  EXPECT_THAT(parse_error(image(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})", 8)), HasSubstr("trailing bytes"));
}

TEST(Safetensors, WriteThenReadRoundTrip) {
  test::TempDir dir;
  const std::vector<float> values{1.5f, -2.0f, 3.25f};
  const std::vector<int64_t> ints{7, -9};
  write_safetensors(dir / "x.safetensors",
                    {{"v", DType::F32, {3}, std::as_bytes(std::span(values))}, {"i", DType::I64, {2, 1}, std::as_bytes(std::span(ints))}},
                    {{"source_file", "x.pkl"}});
  const auto f = SafetensorsFile::open(dir / "x.safetensors");
  EXPECT_EQ(f.metadata().at("source_file"), "x.pkl");
  ASSERT_EQ(f.tensors().size(), 2u);
  EXPECT_EQ(f.tensors()[0].name, "v");
  EXPECT_EQ(0, std::memcmp(f.tensors()[0].bytes.data(), values.data(), 12));
  EXPECT_EQ(f.tensors()[1].shape, (std::vector<int64_t>{2, 1}));
  EXPECT_EQ(reinterpret_cast<uintptr_t>(f.tensors()[0].bytes.data()) % 8, 0u);  // header padded
  EXPECT_FALSE(std::filesystem::exists(dir / "x.safetensors.partial"));
}

TEST(Safetensors, WriterRefusesInconsistentTensors) {
  test::TempDir dir;
  const std::vector<float> values{1.0f, 2.0f};
  EXPECT_THROW(write_safetensors(dir / "x.safetensors", {{"v", DType::F32, {3}, std::as_bytes(std::span(values))}}, {}), WeightError);
  EXPECT_THROW(write_safetensors(dir / "x.safetensors",
                                 {{"v", DType::F32, {2}, std::as_bytes(std::span(values))}, {"v", DType::F32, {2}, std::as_bytes(std::span(values))}}, {}),
               WeightError);
  EXPECT_THROW(write_safetensors(dir / "x.safetensors", {{"bad\xff", DType::F32, {2}, std::as_bytes(std::span(values))}}, {}), WeightError);
}

TEST(Safetensors, MissingFileNamesIt) {
  try {
    SafetensorsFile::open("/nonexistent/w.safetensors");
    FAIL();
  } catch (const WeightError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/w.safetensors"));
  }
}

}  // namespace
}  // namespace dytanvo::weights
