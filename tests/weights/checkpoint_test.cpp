// The PyTorch checkpoint reader against files written by torch.save (make_checkpoints.py).
#include "runtime/weights/checkpoint.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>

#include "runtime/weights/pickle.h"
#include "runtime/weights/safetensors.h"
#include "tests/weights/test_util.h"

namespace dytanvo::weights {
namespace {

using test::fixture;
using ::testing::HasSubstr;

std::string error_of(const std::filesystem::path& p) {
  try {
    Checkpoint::open(p);
  } catch (const WeightError& e) {
    return e.what();
  }
  return "<no error>";
}

class ValidCheckpoint : public ::testing::TestWithParam<std::string> {};

TEST_P(ValidCheckpoint, TensorsMatchTorchExactly) {
  const Checkpoint ck = Checkpoint::open(fixture(GetParam()));
  const SafetensorsFile expected = SafetensorsFile::open(test::expected_for(GetParam()));
  ASSERT_EQ(ck.tensors().size(), expected.tensors().size());
  for (size_t i = 0; i < ck.tensors().size(); ++i) {
    const CheckpointTensor& t = ck.tensors()[i];
    const TensorInfo& e = expected.tensors()[i];
    SCOPED_TRACE(t.name);
    EXPECT_EQ(t.name, e.name);
    EXPECT_EQ(t.dtype, e.dtype);
    EXPECT_EQ(t.shape, e.shape);
    const std::vector<std::byte> bytes = ck.contiguous_bytes(t);
    ASSERT_EQ(bytes.size(), e.bytes.size());
    EXPECT_TRUE(std::equal(bytes.begin(), bytes.end(), e.bytes.begin()));
  }
}

TEST_P(ValidCheckpoint, ModulePrefixIsRemoved) {
  const Checkpoint ck = Checkpoint::open(fixture(GetParam()));
  for (const auto& t : ck.tensors()) EXPECT_FALSE(t.name.starts_with("module.")) << t.name;
}

INSTANTIATE_TEST_SUITE_P(Fixtures, ValidCheckpoint, ::testing::ValuesIn(test::valid_checkpoints()),
                         [](const auto& info) { return test::stem_of(info.param); });

TEST(Checkpoint, DetectsFormatByContent) {
  EXPECT_EQ(Checkpoint::open(fixture("small_zip.pt")).format(), Checkpoint::Format::Zip);
  EXPECT_EQ(Checkpoint::open(fixture("small_legacy.pkl")).format(), Checkpoint::Format::Legacy);
}

TEST(Checkpoint, UnwrapsStateDictAndKeepsOtherEntries) {
  for (const char* file : {"nested_zip.pt", "nested_legacy.pkl"}) {
    const Checkpoint ck = Checkpoint::open(fixture(file));
    ASSERT_NE(ck.find("conv.0.weight"), nullptr) << file;
    const CheckpointTensor* mean = ck.find("mean_L");
    ASSERT_NE(mean, nullptr);
    EXPECT_EQ(mean->dtype, DType::F64);
    EXPECT_EQ(mean->shape, (std::vector<int64_t>{2, 3}));
    EXPECT_EQ(ck.to_float32(*mean)[5], 0.3f);
    ASSERT_TRUE(ck.metadata().count("iters"));
    EXPECT_EQ(ck.metadata().at("iters"), "7");
  }
}

TEST(Checkpoint, KeepsPlainValuesAsJsonMetadata) {
  const Checkpoint ck = Checkpoint::open(fixture("zoo_zip.pt"));
  EXPECT_EQ(ck.metadata().at("count"), "3");
  EXPECT_EQ(ck.metadata().at("label"), "\"dtype zoo\"");
  EXPECT_EQ(ck.metadata().at("np_scalar"), "0.125");
}

TEST(Checkpoint, BatchNormCounterIsInt64) {
  const Checkpoint ck = Checkpoint::open(fixture("small_legacy.pkl"));
  const CheckpointTensor* n = ck.find("bn.num_batches_tracked");
  ASSERT_NE(n, nullptr);
  EXPECT_EQ(n->dtype, DType::I64);
  EXPECT_TRUE(n->shape.empty());
  const auto bytes = ck.contiguous_bytes(*n);
  int64_t v = 0;
  std::memcpy(&v, bytes.data(), 8);
  EXPECT_EQ(v, 12345678901);
}

TEST(Checkpoint, NonContiguousViewsAreCopiedOut) {
  const Checkpoint ck = Checkpoint::open(fixture("zoo_legacy.pkl"));
  const auto base = ck.to_float32(*ck.find("base"));        // [3,4]
  const auto transposed = ck.to_float32(*ck.find("transposed"));  // [4,3]
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(transposed[r * 3 + c], base[c * 4 + r]);
  EXPECT_FALSE(ck.find("transposed")->is_contiguous());
  EXPECT_EQ(ck.find("slice")->offset, 17u);
}

class HostileCheckpoint : public ::testing::TestWithParam<std::pair<std::string, std::string>> {};

TEST_P(HostileCheckpoint, RefusedNamingTheGlobal) {
  const auto& [file, global] = GetParam();
  EXPECT_THAT(error_of(fixture(file)), HasSubstr("global '" + global + "' is not allowed"));
  EXPECT_FALSE(std::filesystem::exists(fixture("PWNED")));
}

INSTANTIATE_TEST_SUITE_P(
    Fixtures, HostileCheckpoint,
    ::testing::Values(std::pair{"hostile_os_system_legacy.pkl", "os.system"}, std::pair{"hostile_os_system_zip.pt", "os.system"},
                      std::pair{"hostile_builtins_eval_legacy.pkl", "builtins.eval"},
                      std::pair{"hostile_builtins_eval_zip.pt", "builtins.eval"},
                      std::pair{"hostile_posix_system_legacy.pkl", "posix.system"},
                      std::pair{"hostile_posix_system_zip.pt", "posix.system"}),
    [](const auto& info) { return test::stem_of(info.param.first); });

class CorruptCheckpoint : public ::testing::TestWithParam<std::pair<std::string, std::string>> {};

TEST_P(CorruptCheckpoint, RefusedWithClearError) {
  const auto& [file, message] = GetParam();
  const std::string error = error_of(fixture(file));
  EXPECT_THAT(error, HasSubstr(file));
  EXPECT_THAT(error, HasSubstr(message));
}

INSTANTIATE_TEST_SUITE_P(
    Fixtures, CorruptCheckpoint,
    ::testing::Values(std::pair{"bad_count_legacy.pkl", "4611686018427387904 elements in the file"},
                      std::pair{"bad_deflated_zip.pt", "is compressed (method 8)"},
                      std::pair{"bad_offset_zip.pt", "lies outside the file"},
                      std::pair{"bad_wrong_magic.pt", "magic number"},
                      std::pair{"bad_not_a_checkpoint.pt", "not a PyTorch checkpoint"},
                      std::pair{"bad_view_offset_zip.pt", "reaches element 4 of a storage with 4 elements"},
                      std::pair{"bad_view_stride_zip.pt", "reaches element 4"},
                      std::pair{"bad_view_huge_size_zip.pt", "element count overflows"},
                      std::pair{"bad_view_expand_bomb_zip.pt", "would expand to"},
                      std::pair{"bad_view_negative_zip.pt", "negative"},
                      std::pair{"bad_view_rank_mismatch_zip.pt", "differ in length"},
                      std::pair{"bad_view_numel_vs_bytes_zip.pt", "declares 1000 elements"}),
    [](const auto& info) { return test::stem_of(info.param.first); });

TEST(Checkpoint, MissingFileNamesIt) { EXPECT_THAT(error_of("/nonexistent/x.pkl"), HasSubstr("/nonexistent/x.pkl: cannot open")); }

// Every truncation of a valid file is refused with a WeightError (never a crash or other error).
TEST(Checkpoint, EveryTruncationIsRefused) {
  for (const char* file : {"small_zip.pt", "small_legacy.pkl"}) {
    const auto data = test::read_bytes(fixture(file));
    for (size_t len = 0; len < data.size(); ++len) {
      const std::span<const std::byte> part(data.data(), len);
      EXPECT_THROW(Checkpoint::parse(part, file), WeightError) << file << " cut at " << len;
    }
  }
}

// Single-byte corruption anywhere: accepted or refused with a WeightError, nothing else.
TEST(Checkpoint, ByteFlipsNeverEscapeAsOtherErrors) {
  for (const char* file : {"zoo_zip.pt", "zoo_legacy.pkl"}) {
    auto data = test::read_bytes(fixture(file));
    for (size_t i = 0; i < data.size(); i += 3) {
      const std::byte saved = data[i];
      data[i] = saved ^ std::byte{0x5a};
      try {
        const Checkpoint ck = Checkpoint::parse(data, file, {.verify_crc = false});
        for (const auto& t : ck.tensors()) ck.to_float32(t);
      } catch (const WeightError&) {
      }
      data[i] = saved;
    }
  }
}

TEST(Checkpoint, ZipCrcMismatchIsReported) {
  auto data = test::read_bytes(fixture("small_zip.pt"));
  const Checkpoint good = Checkpoint::parse(data, "x.pt");
  const auto& t = good.tensors().front();
  const size_t at = static_cast<size_t>(t.storage.data() - reinterpret_cast<const std::byte*>(data.data()));
  data[at] ^= std::byte{1};
  try {
    Checkpoint::parse(data, "x.pt");
    FAIL() << "corruption not detected";
  } catch (const WeightError& e) {
    EXPECT_THAT(e.what(), HasSubstr("CRC mismatch"));
  }
}

// ---- the restricted unpickler on hand-made pickles -------------------------------------------

std::string unpickle_error(const std::string& bytes) {
  pickle::Arena arena;
  try {
    pickle::unpickle(std::as_bytes(std::span(bytes)), arena, nullptr, "t.pkl");
  } catch (const WeightError& e) {
    return e.what();
  }
  return "<no error>";
}

TEST(Unpickler, RefusesUnsupportedOpcodesByName) {
  EXPECT_THAT(unpickle_error("\x80\x02(i__main__\nX\n."), HasSubstr("INST"));
  EXPECT_THAT(unpickle_error(std::string("\x80\x02\x81.", 4)), HasSubstr("NEWOBJ"));
  EXPECT_THAT(unpickle_error("\x80\x02I1\n."), HasSubstr("INT (0x49)"));
}

TEST(Unpickler, RefusesMalformedStreams) {
  EXPECT_THAT(unpickle_error(std::string("\x80\x02h\x05.", 4)), HasSubstr("memo index 5"));
  EXPECT_THAT(unpickle_error(std::string("\x80\x02.", 3)), HasSubstr("stack underflow"));
  EXPECT_THAT(unpickle_error(std::string("\x80\x02X\xff\xff\xff\x7f", 7)), HasSubstr("truncated"));
  EXPECT_THAT(unpickle_error(std::string("\x80\x02t.", 4)), HasSubstr("no MARK"));
  EXPECT_THAT(unpickle_error(std::string("\x80\x02]Ka", 5)), HasSubstr("truncated"));
  EXPECT_THAT(unpickle_error(std::string("\x80\x02X\x02\x00\x00\x00\xc3\x28.", 10)), HasSubstr("UTF-8"));
  EXPECT_THAT(unpickle_error("\x80\x02K\x01K\x02K\x03s."), HasSubstr("not a dict"));
  EXPECT_THAT(unpickle_error("\x80\x02" "ctorch\nFloatStorage\n)R."), HasSubstr("cannot be called"));
  EXPECT_THAT(unpickle_error("\x80\x02" "ctorch\nFloatStorage\nQ."), HasSubstr("BINPERSID"));
}

TEST(Unpickler, AcceptsProtocol4Framing) {
  // PROTO 4, FRAME, SHORT_BINUNICODE 'a', MEMOIZE, STACK_GLOBAL of collections.OrderedDict, ...
  const std::string p = std::string("\x80\x04\x95\x00\x00\x00\x00\x00\x00\x00\x00", 11) +
                        "\x8c\x0b" "collections\x94\x8c\x0bOrderedDict\x94\x93\x94)R\x94.";
  pickle::Arena arena;
  const auto r = pickle::unpickle(std::as_bytes(std::span(p)), arena, nullptr, "t.pkl");
  EXPECT_EQ(r.root->kind, pickle::Kind::Dict);
  EXPECT_EQ(r.end_offset, p.size());
}

// Structures that are legal pickles but absurd checkpoints: refused, no hang, no overflow.
Checkpoint legacy_with_main_pickle(const std::string& main) {
  static const std::string head = "\x80\x02\x8a\x0a\x6c\xfc\x9c\x46\xf9\x20\x6a\xa8\x50\x19.\x80\x02M\xe9\x03.\x80\x02}.";
  static std::string file;
  file = head + main + std::string("\x80\x02].", 4);
  return Checkpoint::parse(std::as_bytes(std::span(file)), "t.pkl");
}

TEST(Checkpoint, DeepNestingIsRefused) {
  std::string deep = std::string("\x80\x02}X\x01\x00\x00\x00k", 9);
  for (int i = 0; i < 100000; ++i) deep += "]";
  for (int i = 1; i < 100000; ++i) deep += "a";
  deep += "s.";
  try {
    legacy_with_main_pickle(deep);
    FAIL();
  } catch (const WeightError& e) {
    EXPECT_THAT(e.what(), HasSubstr("nesting deeper"));
  }
}

TEST(Checkpoint, SelfReferenceIsRefused) {
  // d = {'k': l}; l.append(l)  (BINPUT 0 / BINGET 0 of the list)
  const std::string cyclic = std::string("\x80\x02}X\x01\x00\x00\x00k]q\x00h\x00" "as.", 17);
  EXPECT_THROW(legacy_with_main_pickle(cyclic), WeightError);
}

TEST(Checkpoint, SharedSubtreesCannotExplode) {
  // l0 = [1]; l_{i+1} = [l_i, l_i]: 2^40 leaves reachable from 40 lists.
  std::string p = std::string("\x80\x02}X\x01\x00\x00\x00k]K\x01" "a", 13);
  for (int i = 0; i < 40; ++i) p += std::string("q\x00\x30(h\x00h\x00l", 9);
  p += "s.";
  EXPECT_THROW(legacy_with_main_pickle(p), WeightError);
}

TEST(Checkpoint, TopLevelMustBeADict) {
  try {
    legacy_with_main_pickle("\x80\x02K\x05.");
    FAIL();
  } catch (const WeightError& e) {
    EXPECT_THAT(e.what(), HasSubstr("not a dict"));
  }
}

}  // namespace
}  // namespace dytanvo::weights
