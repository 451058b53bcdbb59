// weights_tool as users run it: exit codes, listings against torch.load, convert round trips.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <fstream>
#include <functional>
#include <sstream>
#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "dytanvo/manifests/manifests.h"
#include "runtime/weights/safetensors.h"
#include "tests/weights/test_util.h"

namespace dytanvo::weights {
namespace {

using test::fixture;
using ::testing::HasSubstr;

struct ToolRun {
  int code = -1;
  std::string out, err;
};

// Runs weights_tool with `args` (already shell-quoted where needed).
ToolRun run_tool(const std::string& args) {
  const auto err_file = std::filesystem::temp_directory_path() / ("weights_tool_err_" + std::to_string(::getpid()));
  const std::string cmd = std::string(WEIGHTS_TOOL_PATH) + " " + args + " 2>" + err_file.string();
  ToolRun r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = ::pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = test::read_text(err_file);
  std::filesystem::remove(err_file);
  return r;
}

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

// "name dtype shape numel" -> "name shape numel" (dtype changes on conversion).
std::string without_dtypes(const std::string& listing) {
  std::string out, line;
  std::istringstream in(listing);
  while (std::getline(in, line)) {
    const size_t a = line.find(' '), b = line.find(' ', a + 1);
    out += line.substr(0, a) + line.substr(b) + "\n";
  }
  return out;
}

const std::vector<std::string> kListed{"small_zip.pt",  "small_legacy.pkl", "module_zip.pt", "module_legacy.pkl",
                                       "nested_zip.pt", "nested_legacy.pkl", "zoo_zip.pt",   "zoo_legacy.pkl"};

class ToolOnCheckpoint : public ::testing::TestWithParam<std::string> {};

TEST_P(ToolOnCheckpoint, ListMatchesTorchLoad) {
  const ToolRun r = run_tool("list " + q(fixture(GetParam())));
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, test::read_text(fixture(test::stem_of(GetParam()) + ".listing.txt")));
}

TEST_P(ToolOnCheckpoint, ConvertThenListKeepsNamesAndShapes) {
  test::TempDir dir;
  const auto out = dir / "w.safetensors";
  const ToolRun c = run_tool("convert " + q(fixture(GetParam())) + " " + q(out));
  ASSERT_EQ(c.code, 0) << c.err;
  const ToolRun l = run_tool("list " + q(out));
  EXPECT_EQ(l.code, 0) << l.err;
  const std::string listing = test::read_text(fixture(test::stem_of(GetParam()) + ".listing.txt"));
  EXPECT_EQ(without_dtypes(l.out), without_dtypes(listing));
  EXPECT_THAT(l.out, ::testing::Not(HasSubstr(" F16 ")));  // floating tensors became F32
  EXPECT_THAT(l.out, ::testing::Not(HasSubstr(" F64 ")));
}

// pkl -> safetensors (--keep-dtype) -> bytes identical to what torch holds.
TEST_P(ToolOnCheckpoint, KeepDtypeRoundTripIsExact) {
  test::TempDir dir;
  const auto out = dir / "w.safetensors";
  ASSERT_EQ(run_tool("convert --keep-dtype " + q(fixture(GetParam())) + " " + q(out)).code, 0);
  const auto got = SafetensorsFile::open(out);
  const auto want = SafetensorsFile::open(test::expected_for(GetParam()));
  ASSERT_EQ(got.tensors().size(), want.tensors().size());
  for (size_t i = 0; i < want.tensors().size(); ++i) {
    const auto& g = got.tensors()[i];
    const auto& w = want.tensors()[i];
    EXPECT_EQ(g.name, w.name);
    EXPECT_EQ(g.dtype, w.dtype) << w.name;
    EXPECT_EQ(g.shape, w.shape) << w.name;
    ASSERT_EQ(g.bytes.size(), w.bytes.size()) << w.name;
    EXPECT_TRUE(std::equal(g.bytes.begin(), g.bytes.end(), w.bytes.begin())) << w.name;
  }
}

INSTANTIATE_TEST_SUITE_P(Fixtures, ToolOnCheckpoint, ::testing::ValuesIn(kListed),
                         [](const auto& info) { return test::stem_of(info.param); });

TEST(Tool, ConvertRecordsSourceAndHash) {
  test::TempDir dir;
  const auto out = dir / "w.safetensors";
  ASSERT_EQ(run_tool("convert " + q(fixture("nested_legacy.pkl")) + " " + q(out)).code, 0);
  const auto st = SafetensorsFile::open(out);
  EXPECT_EQ(st.metadata().at("source_file"), "nested_legacy.pkl");
  EXPECT_EQ(st.metadata().at("source_format"), "pytorch-legacy");
  EXPECT_EQ(st.metadata().at("iters"), "7");
  FILE* p = ::popen(("sha256sum " + q(fixture("nested_legacy.pkl"))).c_str(), "r");
  char hex[65] = {};
  ASSERT_EQ(std::fread(hex, 1, 64, p), 64u);
  ::pclose(p);
  EXPECT_EQ(st.metadata().at("source_sha256"), std::string(hex));
}

// convert never replaces its input, replaces an existing output only with --force, and leaves no
// partial file behind when it fails.
TEST(Tool, ConvertKeepsInputAndExistingFiles) {
  test::TempDir dir;
  const auto in = dir / "w.pt";
  std::filesystem::copy_file(fixture("small_zip.pt"), in);
  const auto before = test::read_text(in);
  ToolRun r = run_tool("convert " + q(in) + " " + q(in));
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("is the input file itself"));
  r = run_tool("convert --force " + q(in) + " " + q(dir / "." / "w.pt"));
  EXPECT_NE(r.code, 0) << "--force must not replace the input either";
  EXPECT_EQ(test::read_text(in), before);

  const auto out = dir / "w.safetensors";
  ASSERT_EQ(run_tool("convert " + q(in) + " " + q(out)).code, 0);
  const auto first = test::read_text(out);
  r = run_tool("convert " + q(fixture("nested_zip.pt")) + " " + q(out));
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("exists; pass --force"));
  EXPECT_EQ(test::read_text(out), first);
  r = run_tool("convert --force " + q(fixture("nested_zip.pt")) + " " + q(out));
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(test::read_text(out), first);

  // A failing conversion (a truncated checkpoint) leaves neither the output nor a partial file.
  const auto cut = dir / "cut.pt";
  {
    const std::string bytes = test::read_text(fixture("small_zip.pt"));
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  const auto failed = dir / "failed.safetensors";
  EXPECT_NE(run_tool("convert " + q(cut) + " " + q(failed)).code, 0);
  EXPECT_FALSE(std::filesystem::exists(failed));
  EXPECT_FALSE(std::filesystem::exists(dir / "failed.safetensors.partial"));
  // Nor when the output's folder does not exist.
  EXPECT_NE(run_tool("convert " + q(in) + " " + q(dir / "no_such_dir" / "x.safetensors")).code, 0);
  EXPECT_FALSE(std::filesystem::exists(dir / "no_such_dir"));
}

class ToolBadInput : public ::testing::TestWithParam<std::string> {};

TEST_P(ToolBadInput, OneLineErrorNamingTheFile) {
  test::TempDir dir;
  for (const std::string cmd : {"list", "convert", "verify"}) {
    std::string args = cmd + " " + q(fixture(GetParam()));
    if (cmd == "convert") args += " " + q(dir / "out.safetensors");
    if (cmd == "verify") args += " --model pwc";
    const ToolRun r = run_tool(args);
    EXPECT_EQ(r.code, 2) << args;
    EXPECT_THAT(r.err, HasSubstr(GetParam())) << args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "out.safetensors"));
  }
}

INSTANTIATE_TEST_SUITE_P(Fixtures, ToolBadInput,
                         ::testing::Values("does_not_exist.pt", "bad_empty.pt", "bad_not_a_checkpoint.pt", "bad_wrong_magic.pt",
                                           "bad_count_legacy.pkl", "bad_deflated_zip.pt", "bad_offset_zip.pt",
                                           "hostile_os_system_legacy.pkl", "hostile_posix_system_zip.pt"),
                         [](const auto& info) {
                           std::string n = test::stem_of(info.param);
                           return n;
                         });

TEST(Tool, UsageErrorsAreNonZero) {
  EXPECT_NE(run_tool("").code, 0);
  EXPECT_NE(run_tool("frobnicate x").code, 0);
  EXPECT_NE(run_tool("verify " + q(fixture("small_zip.pt")) + " --model resnet").code, 0);
  EXPECT_NE(run_tool("convert " + q(fixture("small_zip.pt"))).code, 0);
}

// A safetensors file with exactly the tensors of a manifest (zeros), minus/plus edits.
void write_manifest_file(const std::filesystem::path& path, const std::vector<ExpectedTensor>& manifest,
                         const std::function<void(std::string&, std::vector<int64_t>&, std::vector<float>&)>& edit = {}) {
  std::vector<std::string> names;
  std::vector<std::vector<int64_t>> shapes;
  std::vector<std::vector<float>> data;
  for (const auto& t : manifest) {
    std::string name = t.name;
    std::vector<int64_t> shape = t.shape;
    std::vector<float> values(static_cast<size_t>(manifests::element_count(t)), 0.0f);
    if (edit) edit(name, shape, values);
    if (name.empty()) continue;
    values.resize(static_cast<size_t>(manifests::element_count({name, shape})));
    names.push_back(name);
    shapes.push_back(shape);
    data.push_back(std::move(values));
  }
  std::vector<TensorToWrite> tensors;
  for (size_t i = 0; i < names.size(); ++i) tensors.push_back({names[i], DType::F32, shapes[i], std::as_bytes(std::span(data[i]))});
  write_safetensors(path, tensors, {});
}

TEST(Tool, VerifyAcceptsCompleteFiles) {
  test::TempDir dir;
  for (const std::string model : {"pwc", "pose", "vonet"}) {
    write_manifest_file(dir / "w.safetensors", *manifests::by_model_name(model));
    const ToolRun r = run_tool("verify " + q(dir / "w.safetensors") + " --model " + model);
    EXPECT_EQ(r.code, 0) << r.out << r.err;
    EXPECT_THAT(r.out, HasSubstr("OK for " + model));
  }
}

TEST(Tool, VerifyListsEveryProblem) {
  test::TempDir dir;
  write_manifest_file(dir / "w.safetensors", manifests::pose(), [](std::string& name, std::vector<int64_t>& shape, std::vector<float>& v) {
    if (name == "layer2.0.conv2.bias") name.clear();                   // missing
    if (name == "firstconv.0.0.weight") shape = {32, 6, 3, 3};         // wrong shape
    if (name == "voflow_rot.2.weight") v[5] = std::nanf("");           // NaN
    if (name == "voflow_rot.2.bias") v[0] = INFINITY;                  // Inf
  });
  const ToolRun r = run_tool("verify " + q(dir / "w.safetensors") + " --model pose");
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.out, HasSubstr("missing: layer2.0.conv2.bias [128]"));
  EXPECT_THAT(r.out, HasSubstr("wrong shape: firstconv.0.0.weight is [32,6,3,3], expected [32,5,3,3]"));
  EXPECT_THAT(r.out, HasSubstr("non-finite: voflow_rot.2.weight has 1 NaN/Inf values"));
  EXPECT_THAT(r.out, HasSubstr("non-finite: voflow_rot.2.bias has 1 NaN/Inf values"));
  EXPECT_THAT(r.out, HasSubstr("FAILED for pose"));
}

TEST(Tool, VerifyReportsUnexpectedAndStrictFailsOnThem) {
  test::TempDir dir;
  write_manifest_file(dir / "w.safetensors", manifests::pwc(), [](std::string& name, std::vector<int64_t>&, std::vector<float>&) {
    if (name == "dc_conv7.bias") name = "module.dc_conv7.bias";  // stripped on load: still fine
    if (name == "deconv2.bias") name = "extra.bias";              // optional one replaced by an unknown one
  });
  const ToolRun loose = run_tool("verify " + q(dir / "w.safetensors") + " --model pwc");
  EXPECT_EQ(loose.code, 0) << loose.out;
  EXPECT_THAT(loose.out, HasSubstr("unexpected: extra.bias"));
  EXPECT_EQ(run_tool("verify --strict " + q(dir / "w.safetensors") + " --model pwc").code, 1);
  // the pose file is no PWC: everything missing
  write_manifest_file(dir / "p.safetensors", manifests::pose());
  EXPECT_EQ(run_tool("verify " + q(dir / "p.safetensors") + " --model pwc").code, 1);
}

TEST(Tool, VerifyOnCheckpointDirectly) {
  const ToolRun r = run_tool("verify " + q(fixture("small_zip.pt")) + " --model vonet");
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.out, HasSubstr("missing: flowNet.conv1a.0.weight [16,3,3,3]"));
  EXPECT_THAT(r.out, HasSubstr("unexpected: conv.0.weight"));
}

}  // namespace
}  // namespace dytanvo::weights
