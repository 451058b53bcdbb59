// MiDaS against the PyTorch model written from spec/midas.md (tests/reference/midas_ref.py), on
// random weights with non-trivial BatchNorm statistics (fixtures from make_midas_fixtures.py):
// each stage fed the reference's inputs (teacher forcing), and the whole network free-running.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "dytanvo/nets/midas_net.h"
#include "runtime/weights/safetensors.h"
#include "support/test_support.h"

namespace dytanvo::test {
namespace {

namespace fs = std::filesystem;

constexpr double kStageRtol = 1e-5;  // per stage, relative to each tensor's largest magnitude
constexpr double kOutputRtol = 1e-4;  // the whole network free-running (the target)

// The stages of MidasNet::stage_segments() and the kept tensors each computes.
const std::vector<std::vector<std::string>> kStageOutputs = {
    {"layer_1", "layer_1_rn"}, {"layer_2", "layer_2_rn"}, {"layer_3", "layer_3_rn"}, {"layer_4", "layer_4_rn"},
    {"rcu_4_2", "path_4"},     {"path_3"},                {"path_2"},                {"path_1"},
    {"head_0", "head_1", "head_2", "out"}};

struct MidasFixture {
  fs::path dir = fs::path(NETWORK_FIXTURE_DIR) / "midas128";
  weights::SafetensorsFile input = weights::SafetensorsFile::open(dir / "input.safetensors");
  weights::SafetensorsFile ref = weights::SafetensorsFile::open(dir / "intermediates_midas.safetensors");
  std::vector<float> floats(const weights::SafetensorsFile& f, const std::string& name) const {
    return f32_tensor(f, name, "MiDaS fixture");
  }
};

bool in_quads(const rt::Tensor& t) { return t.layout() == rt::ops::ChannelLayout::ChannelQuads; }

struct Recorded {
  rt::Program program;
  MidasNet net;
  rt::Tensor out;
  std::map<std::string, rt::Tensor> kept;
  Recorded(const weights::WeightStore& store, int h, int w, uint64_t head_chunk_bytes = 0)
      : program(context(), "midas_parity"), net(program, store, h, w, true, head_chunk_bytes) {
    out = program.persistent({1, 1, h, w}, "depth");
    net.record(out);
    for (const auto& k : net.intermediates()) kept[k.name] = k.tensor;
    program.finalize();
  }
};

// The 422 MB checkpoint is read once for all the tests.
const weights::WeightStore& midas_store() {
  static const weights::WeightStore store = weights::WeightStore::open(MidasFixture().dir / "midas.pt");
  return store;
}

class MidasParity : public GpuTest {
 protected:
  MidasFixture fx;
  const weights::WeightStore& store = midas_store();
  int h() const { return int(fx.input.find("input")->shape[2]); }
  int w() const { return int(fx.input.find("input")->shape[3]); }
};

TEST_F(MidasParity, EachStageMatchesPyTorchWithTeacherForcing) {
  Recorded r(store, h(), w());
  ASSERT_EQ(r.net.stage_segments().size(), kStageOutputs.size());
  r.program.write(r.net.input(), fx.floats(fx.input, "input"));
  for (size_t s = 0; s < kStageOutputs.size(); ++s) {
    // Everything earlier stages computed, as the reference computed it.
    for (size_t e = 0; e < s; ++e)
      for (const auto& name : kStageOutputs[e]) write_planar(r.program, r.kept.at(name), fx.floats(fx.ref, name));
    r.program.run(r.net.stage_segments()[s]);
    for (const auto& name : kStageOutputs[s])
      expect_close(read_planar(r.program, r.kept.at(name)), fx.floats(fx.ref, name), kStageRtol, "MiDaS " + name);
  }
}

TEST_F(MidasParity, WholeNetworkMatchesPyTorch) {
  Recorded r(store, h(), w());
  EXPECT_EQ(in_quads(r.kept.at("layer_1")), context().tuning().winograd) << "the encoder's layout";
  r.program.write(r.net.input(), fx.floats(fx.input, "input"));
  r.program.run();
  const auto got = r.program.read(r.out);
  expect_close(got, fx.floats(fx.ref, "out"), kOutputRtol, "MiDaS output");
  size_t positive = 0;
  for (float v : got) positive += v > 0 ? 1 : 0;
  EXPECT_GT(positive, got.size() / 10) << "the fixture's output should not be mostly the final ReLU's zeros";
}

// The head's x2 upsample in chunks of 32 channels (as 448x576 needs on lavapipe, whose buffers
// cannot hold all 128 channels): the same results.
TEST_F(MidasParity, HeadInChannelChunksMatchesPyTorch) {
  const uint64_t chunk_bytes = uint64_t(32) * h() * w() * 4;
  Recorded r(store, h(), w(), chunk_bytes);
  EXPECT_EQ(r.kept.count("head_1"), 0u) << "the upsampled head should not be stored whole";
  r.program.write(r.net.input(), fx.floats(fx.input, "input"));
  r.program.run();
  expect_close(r.program.read(r.kept.at("head_2")), fx.floats(fx.ref, "head_2"), kOutputRtol, "MiDaS head_2 (chunked)");
  expect_close(r.program.read(r.out), fx.floats(fx.ref, "out"), kOutputRtol, "MiDaS output (chunked)");
}

// Without Winograd (the GPU default until measured) the encoder stays planar: the same results.
TEST_F(MidasParity, WholeNetworkMatchesPyTorchWithoutWinograd) {
  rt::ScopedTuning direct(context(), "DYTANVO_WINOGRAD", "0");
  Recorded r(store, h(), w());
  EXPECT_FALSE(in_quads(r.kept.at("layer_1")));
  r.program.write(r.net.input(), fx.floats(fx.input, "input"));
  r.program.run();
  expect_close(r.program.read(r.out), fx.floats(fx.ref, "out"), kOutputRtol, "MiDaS output (direct kernels)");
}

TEST_F(GpuTest, MidasRefusesSizesThatAreNotMultiplesOf32) {
  EXPECT_THROW(MidasNet::check_size(448, 570), rt::RuntimeError);
  EXPECT_THROW(MidasNet::check_size(0, 576), rt::RuntimeError);
  EXPECT_NO_THROW(MidasNet::check_size(448, 576));
}

}  // namespace
}  // namespace dytanvo::test
