// PWC-DC and VOFlowRes on the device against the PyTorch reference (tests/reference), same random
// weights, comparing every named intermediate, not just the outputs; and in fp16 storage, the
// outputs (see kFp16FlowRtol).
//
// Tolerances (relative to each tensor's largest magnitude): 1e-5 for the pyramid and the pose
// layers, whose sums differ from PyTorch's only by float32 reordering; 1e-4 for the decoder, where
// those differences pass through five levels of correlation, warping and 30 convolutions; the
// final flow is also held to 1e-4 px/20 absolute. Warp masks are binary: they must agree except
// where the reference's mask value lies within float rounding of the 0.9999 threshold, which this
// fixture is checked not to contain (no flip is tolerated).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <tuple>

#include "dytanvo/nets/pose_net.h"
#include "dytanvo/nets/pwc_net.h"
#include "support/test_support.h"

namespace dytanvo::test {
namespace {

struct Reference {
  weights::SafetensorsFile file;
  std::vector<float> floats(const std::string& name) const {
    const auto* t = file.find(name);
    if (!t) throw std::runtime_error("reference has no tensor '" + name + "'");
    std::vector<float> v(t->numel());
    std::memcpy(v.data(), t->bytes.data(), v.size() * 4);
    return v;
  }
  bool has(const std::string& name) const { return file.find(name) != nullptr; }
};

std::string fixture(const std::string& set, const std::string& file) {
  return std::string(NETWORK_FIXTURE_DIR) + "/" + set + "/" + file;
}

double tolerance_for(const std::string& name) {
  const bool pyramid = name.rfind("c1_", 0) == 0 || name.rfind("c2_", 0) == 0;
  return pyramid ? 1e-5 : 1e-4;
}

// fp16 storage (every tensor, the weights and the Winograd scratch rounded to fp16, fp32
// arithmetic) against the same float32 reference: only the outputs are compared, with
// tolerances from fp16's 2^-11 relative rounding carried through each network, with margin
// over the measured worst (flow: 2.2e-3 of its largest magnitude at 448x640, 1.6e-3 at
// 384x512; raw pose: 6.5e-4 and 1.4e-3).
constexpr double kFp16FlowRtol = 1e-2, kFp16PoseRtol = 1e-2;

// (fixture set, storage precision)
using ParityParam = std::tuple<std::string, rt::Element>;
const auto kParityParams = ::testing::Combine(::testing::Values("n448", "n384"),
                                              ::testing::Values(rt::Element::F32, rt::Element::F16));
std::string parity_name(const ::testing::TestParamInfo<ParityParam>& info) {
  return std::get<0>(info.param) + "_" + rt::element_name(std::get<1>(info.param));
}

class PwcParity : public GpuTest, public ::testing::WithParamInterface<ParityParam> {};

TEST_P(PwcParity, IntermediatesMatchReference) {
  const auto& [set, storage] = GetParam();
  const bool fp16 = storage == rt::Element::F16;
  Reference ref{weights::SafetensorsFile::open(fixture(set, "intermediates_pwc.safetensors"))};
  const auto input_shape = ref.file.find("input")->shape;  // [1, 6, H, W]
  const int H = int(input_shape[2]), W = int(input_shape[3]);
  // The legacy-format, bare-key checkpoint, read directly.
  const auto store = weights::WeightStore::open(fixture(set, "flownet.pkl"));

  rt::Program program(context(), "pwc_parity", storage);
  PwcNet net(program, store, H, W, /*keep_intermediates=*/!fp16);
  rt::Tensor image1 = program.persistent({1, 3, H, W}, "image1"), image2 = program.persistent({1, 3, H, W}, "image2");
  auto c1 = net.make_pyramid("c1"), c2 = net.make_pyramid("c2");
  rt::Tensor flow = program.persistent({1, 2, H / 4, W / 4}, "flow");
  net.pyramid(image1, c1, "c1");
  net.pyramid(image2, c2, "c2");
  net.decode(c1, c2, flow);
  program.finalize();

  const auto input = ref.floats("input");
  const size_t plane3 = size_t(3) * H * W;
  program.write(image1, std::span<const float>(input).subspan(0, plane3));
  program.write(image2, std::span<const float>(input).subspan(plane3, plane3));
  program.run();
  if (fp16) {
    expect_close(program.read(flow), ref.floats("flow"), kFp16FlowRtol, set + "/flow (fp16)");
    return;
  }

  size_t compared = 0;
  for (const auto& kept : net.intermediates()) {
    if (!ref.has(kept.name)) continue;
    ++compared;
    expect_close(read_planar(program, kept.tensor), ref.floats(kept.name), tolerance_for(kept.name), set + "/" + kept.name);
  }
  EXPECT_GE(compared, 40u) << "too few intermediates matched reference names";
  const auto got = program.read(flow), want = ref.floats("flow");
  expect_close(got, want, 1e-4, set + "/flow");
  double worst = 0;
  for (size_t i = 0; i < want.size(); ++i) worst = std::max(worst, double(std::fabs(got[i] - want[i])));
  EXPECT_LT(worst, 1e-4) << "final flow, px/20";
  RecordProperty("flow_max_abs_error_px", std::to_string(worst * 20));
}

INSTANTIATE_TEST_SUITE_P(Fixtures, PwcParity, kParityParams, parity_name);

class PoseParity : public GpuTest, public ::testing::WithParamInterface<ParityParam> {};

TEST_P(PoseParity, IntermediatesMatchReference) {
  const auto& [set, storage] = GetParam();
  const bool fp16 = storage == rt::Element::F16;
  Reference ref{weights::SafetensorsFile::open(fixture(set, "intermediates_pose.safetensors"))};
  const auto flow_shape = ref.file.find("flow_in")->shape;
  const int h = int(flow_shape[2]), w = int(flow_shape[3]);
  // The zip-format checkpoint with `module.` keys.
  const auto store = weights::WeightStore::open(fixture(set, "posenet.pkl"));

  rt::Program program(context(), "pose_parity", storage);
  PoseNet net(program, store, h, w, /*keep_intermediates=*/!fp16);
  rt::Tensor flow = program.persistent({1, 2, h, w}, "flow"), mask = program.persistent({1, 1, h, w}, "mask");
  rt::Tensor raw = program.persistent({1, 6, 1, 1}, "raw");
  net.record(flow, mask, raw, "pose");
  program.finalize();
  program.write(flow, ref.floats("flow_in"));
  program.write(mask, ref.floats("segmask"));
  program.write(net.intrinsics_slot(), ref.floats("intrinsic"));
  program.run();
  if (fp16) {
    expect_close(program.read(raw), ref.floats("raw"), kFp16PoseRtol, set + "/raw (fp16)");
    return;
  }

  for (const auto& kept : net.intermediates())
    if (ref.has(kept.name)) expect_close(read_planar(program, kept.tensor), ref.floats(kept.name), 1e-5, set + "/" + kept.name);
  expect_close(program.read(net.input().channels(0, 2)), ref.floats("flow_masked"), 1e-6, set + "/flow_masked");
  const auto raw_out = program.read(raw);
  expect_close(raw_out, ref.floats("raw"), 1e-5, set + "/raw");
  expect_close(PoseNet::scale_motion(raw_out), ref.floats("motion"), 1e-5, set + "/motion");
}

INSTANTIATE_TEST_SUITE_P(Fixtures, PoseParity, kParityParams, parity_name);

TEST_F(GpuTest, NetworksRejectInvalidSizesAndWeights) {
  const auto pwc = weights::WeightStore::open(fixture("n448", "flownet.safetensors"));
  const auto pose = weights::WeightStore::open(fixture("n448", "posenet.safetensors"));
  rt::Program program(context(), "invalid");
  EXPECT_THROW(PwcNet(program, pwc, 450, 640), rt::RuntimeError);
  EXPECT_THROW(PoseNet(program, pose, 112, 100), rt::RuntimeError);
  // Swapped files: each manifest check lists the other network's tensors as missing.
  EXPECT_THROW(PwcNet(program, pose, 448, 640), weights::WeightError);
  EXPECT_THROW(PoseNet(program, pwc, 112, 160), weights::WeightError);
}

}  // namespace
}  // namespace dytanvo::test
