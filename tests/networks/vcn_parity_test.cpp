// SegNet's forward_VCN against the PyTorch model written from spec/segnet.md
// (tests/reference/segnet_ref.py), random weights with non-trivial BatchNorm statistics in a
// rigidmask-format checkpoint (fixtures from make_vcn_fixtures.py, 256x320): each stage fed the
// reference's inputs (teacher forcing), and the whole stage free-running against the issue's
// statistical targets.
//
// The soft-argmax's window follows the argmax of 81 scores, so where the reference's best and
// second-best scores are within rounding of each other the window (and that hypothesis's flow
// and entropy) may differ: such near ties are counted, bounded and excluded from the strict
// comparison of the matching stage; every other value is held to 1e-5 of its tensor's largest
// magnitude.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "dytanvo/nets/vcn_net.h"
#include "runtime/weights/safetensors.h"
#include "support/test_support.h"

namespace dytanvo::test {
namespace {

namespace fs = std::filesystem;

constexpr double kStageRtol = 1e-5;
// A hypothesis whose two best scores differ by at most 1e-5 of the level's largest score is a near
// tie (the fixture's near_tie<l>); a fixture must have at most kMaxNearTieFraction of them.
constexpr double kMaxNearTieFraction = 1e-3;

struct VcnFixture {
  explicit VcnFixture(const std::string& name = "vcn256") : dir(fs::path(NETWORK_FIXTURE_DIR) / name) {}
  fs::path dir;
  weights::SafetensorsFile ref = weights::SafetensorsFile::open(dir / "vcn.safetensors");
  std::vector<float> floats(const std::string& name) const { return f32_tensor(ref, name, "VCN fixture"); }
  bool has_tensor(const std::string& name) const { return ref.find(name) != nullptr; }
  int h() const { return int(ref.find("input")->shape[2]); }
  int w() const { return int(ref.find("input")->shape[3]); }
};

// Both fixtures hold the same weights (seed 0); the checkpoint is read once.
const weights::WeightStore& vcn_store() {
  static const weights::WeightStore store = weights::WeightStore::open(VcnFixture().dir / "segnet-sf.pth");
  return store;
}

struct Recorded {
  rt::Program program;
  VcnNet net;
  VcnNet::Outputs out;
  std::map<std::string, rt::Tensor> kept;
  Recorded(int h, int w, const weights::WeightStore& store = vcn_store(),
           manifests::SegnetVariant variant = manifests::SegnetVariant::SceneFlow)
      : program(context(), "vcn_parity"), net(program, store, variant, h, w, true) {
    out = net.make_outputs();
    net.record(out);
    for (const auto& k : net.intermediates()) kept[k.name] = k.tensor;
    program.finalize();
  }
};

// What each stage (VcnNet::stage_segments) computes.
std::vector<std::vector<std::string>> stage_outputs() {
  std::vector<std::vector<std::string>> s{{"conv6", "conv5", "conv4", "conv3", "conv2"}};
  for (int l = 0; l < VcnNet::kLevels; ++l) {
    const std::string n = std::to_string(l);
    s.push_back(l == 0 ? std::vector<std::string>{"fusion_in0"} : std::vector<std::string>{"up_flow" + n, "fusion_in" + n});
    s.push_back(l + 1 < VcnNet::kLevels ? std::vector<std::string>{"va" + n, "flow" + n}
                                        : std::vector<std::string>{"va4", "flow4", "oor"});
  }
  s.push_back({"exp2", "err2", "neg_log_exp2", "f3d2_pred", "dchange2_pre", "dcneto", "dchange2_quarter", "dchange", "dc_unc"});
  return s;
}

constexpr int kCb[VcnNet::kLevels] = {16, 16, 16, 16, 12};

// Per hypothesis k and pixel of level l, whether the reference's two best scores are a near tie.
std::vector<bool> near_ties(const VcnFixture& fx, int l, double& fraction) {
  const std::vector<float> m = fx.floats("near_tie" + std::to_string(l));
  std::vector<bool> tie(m.size());
  size_t count = 0;
  for (size_t i = 0; i < m.size(); ++i) count += tie[i] = m[i] != 0.0f;
  fraction = double(count) / double(m.size());
  return tie;
}

// fusion_in<l> = [entropies (2K) | hypotheses (2K) | c1]: the level's own Cb hypotheses first in
// each half; near-tie hypotheses are left out of the strict comparison (and counted).
void expect_fusion_input_close(const VcnFixture& fx, int l, const std::vector<float>& got, int k2, int plane) {
  double tie_fraction = 0;
  const std::vector<bool> tie = near_ties(fx, l, tie_fraction);
  EXPECT_LE(tie_fraction, kMaxNearTieFraction) << "level " << l << ": too many near ties in the fixture";
  std::vector<float> want = fx.floats("fusion_in" + std::to_string(l));
  std::vector<float> masked_got = got;
  size_t flipped = 0;
  for (int c = 0; c < 2 * k2; ++c) {
    const int own = c % k2;
    if (own >= 2 * kCb[l]) continue;
    for (int p = 0; p < plane; ++p) {
      if (!tie[size_t(own / 2) * plane + p]) continue;
      const size_t at = size_t(c) * plane + p;
      flipped += std::fabs(got[at] - want[at]) > 1e-3f;
      masked_got[at] = want[at];
    }
  }
  std::cout << "[   INFO   ] level " << l << ": " << tie_fraction * 100 << " % near-tie hypotheses, " << flipped
            << " values differing there\n";
  expect_close(masked_got, want, kStageRtol, "VCN fusion_in" + std::to_string(l));
}

class VcnParity : public GpuTest {
 protected:
  VcnFixture fx;
};

TEST_F(VcnParity, EachStageMatchesPyTorchWithTeacherForcing) {
  Recorded r(fx.h(), fx.w());
  const auto stages = stage_outputs();
  ASSERT_EQ(r.net.stage_segments().size(), stages.size());
  r.program.write(r.net.input(), fx.floats("input"));
  for (size_t s = 0; s < stages.size(); ++s) {
    for (size_t e = 0; e < s; ++e)
      for (const auto& name : stages[e]) r.program.write(r.kept.at(name), fx.floats(name));
    r.program.run(r.net.stage_segments()[s]);
    for (const auto& name : stages[s]) {
      const std::vector<float> got = r.program.read(r.kept.at(name));
      if (name.rfind("fusion_in", 0) == 0) {
        const int l = name.back() - '0';
        const rt::Shape sh = r.kept.at(name).shape();
        int k = 0;
        for (int i = 0; i <= l; ++i) k += kCb[i];
        expect_fusion_input_close(fx, l, got, 2 * k, sh.h * sh.w);
      } else {
        expect_close(got, fx.floats(name), kStageRtol, "VCN " + name);
      }
    }
  }
}

// The expansion stage on a smooth flow, where the fit's error stays below 0.1 and the
// expansion differs from 1 (the random network's own flow is too rough for that).
TEST_F(VcnParity, ExpansionOfASmoothFlowMatchesPyTorch) {
  Recorded r(fx.h(), fx.w());
  r.program.write(r.kept.at("conv2"), fx.floats("conv2"));
  r.program.write(r.kept.at("flow4"), fx.floats("smooth.flow4"));
  r.program.run(r.net.stage_segments().back());
  for (const std::string name : {"exp2", "err2", "neg_log_exp2", "f3d2_pred", "dchange2_pre", "dcneto", "dchange", "dc_unc"})
    expect_close(r.program.read(r.kept.at(name)), fx.floats("smooth." + name), kStageRtol, "VCN smooth." + name);
  size_t not_one = 0;
  for (float v : r.program.read(r.kept.at("exp2"))) not_one += v != 1.0f;
  EXPECT_GT(not_one, size_t(fx.h() / 4 * fx.w() / 4 / 2)) << "the smooth flow should keep most expansions off 1";
}

struct Agreement {
  double mean_abs = 0, within = 0;  // mean |gpu - ref| and the fraction within `tol`
};
Agreement agreement(const std::vector<float>& got, const std::vector<float>& want, double tol) {
  Agreement a;
  for (size_t i = 0; i < want.size(); ++i) {
    const double d = std::fabs(double(got[i]) - want[i]);
    a.mean_abs += d;
    a.within += d <= tol;
  }
  a.mean_abs /= double(want.size());
  a.within /= double(want.size());
  return a;
}

// The whole stage free-running (the targets): flow mean error <= 2e-3 px with 99.9 %
// within 0.1 px; depth change mean <= 2e-3 with 99 % within 1e-2; out-of-range and
// uncertainty mean <= 1e-4. Also the level-4 hypotheses that differ (near-tie windows): at most
// one in 10^4 of them. A flipped hypothesis moves the out-of-range logit over the receptive field
// of the dilated fusion stack (radius 33 pixels): at 256x320 one flip covers most of the 64x80
// map, so there (`oor_mean_target` false) the test holds the bulk of the map exact (median error
// <= 1e-5) and checks the mean target at the default size only.
void expect_whole_stage_close(const VcnFixture& fx, bool oor_mean_target, const weights::WeightStore& store = vcn_store(),
                              manifests::SegnetVariant variant = manifests::SegnetVariant::SceneFlow) {
  Recorded r(fx.h(), fx.w(), store, variant);
  r.program.write(r.net.input(), fx.floats("input"));
  r.program.run();
  {
    const std::vector<float> all = r.program.read(r.kept.at("fusion_in4"));
    // The reference's entropies and flows of level 4's own 12 hypotheses (24 + 24 channels).
    const bool own_only = fx.has_tensor("own_hypotheses4");
    const std::vector<float> want = fx.floats(own_only ? "own_hypotheses4" : "fusion_in4");
    const size_t plane = size_t(fx.h() / 4) * (fx.w() / 4);
    const int k2 = 2 * 76;  // level 4's 76 hypotheses
    size_t differing = 0, values = 0;
    for (int half = 0; half < 2; ++half)
      for (int c = 0; c < 24; ++c)
        for (size_t p = 0; p < plane; ++p) {
          const float got = all[(size_t(half * k2 + c)) * plane + p];
          const float ref = want[size_t(own_only ? half * 24 + c : half * k2 + c) * plane + p];
          differing += std::fabs(got - ref) > 1e-3f;
          ++values;
        }
    std::cout << "[   INFO   ] level 4: " << differing << " of " << values << " own-hypothesis values differ by > 1e-3\n";
    EXPECT_LE(double(differing), 1e-4 * double(values));
  }
  const Agreement flow = agreement(r.program.read(r.out.flow), fx.floats("flow4"), 0.1);
  const std::vector<float> oor_got = r.program.read(r.out.oor), oor_want = fx.floats("oor");
  const Agreement oor = agreement(oor_got, oor_want, 0);
  const Agreement dchange = agreement(r.program.read(r.out.dchange), fx.floats("dchange"), 1e-2);
  const Agreement unc = agreement(r.program.read(r.out.dc_unc), fx.floats("dc_unc"), 0);
  std::cout << "[   INFO   ] flow mean " << flow.mean_abs << " px, " << flow.within * 100 << " % within 0.1 px; oor mean "
            << oor.mean_abs << "; dchange mean " << dchange.mean_abs << ", " << dchange.within * 100
            << " % within 1e-2; dc_unc mean " << unc.mean_abs << "\n";
  EXPECT_LE(flow.mean_abs, 2e-3);
  EXPECT_GE(flow.within, 0.999);
  if (oor_mean_target) {
    EXPECT_LE(oor.mean_abs, 1e-4);
  } else {
    std::vector<double> err(oor_want.size());
    for (size_t i = 0; i < err.size(); ++i) err[i] = std::fabs(double(oor_got[i]) - oor_want[i]);
    std::nth_element(err.begin(), err.begin() + err.size() / 2, err.end());
    EXPECT_LE(err[err.size() / 2], 1e-5) << "the out-of-range logit's median error";
  }
  EXPECT_LE(dchange.mean_abs, 2e-3);
  EXPECT_GE(dchange.within, 0.99);
  EXPECT_LE(unc.mean_abs, 1e-4);
}

TEST_F(VcnParity, WholeStageMatchesPyTorch) { expect_whole_stage_close(fx, false); }

// The default segmentation size of a 480x640 (or 448x640) frame.
TEST_F(VcnParity, WholeStageAt576x768MatchesPyTorch) { expect_whole_stage_close(VcnFixture("vcn576"), true); }

// segnet-kitti.pth: the depth-change net has one output and dc_unc is zero (§5).
TEST_F(VcnParity, KittiVariantMatchesPyTorch) {
  const VcnFixture kitti("vcn256kitti");
  const auto store = weights::WeightStore::open(kitti.dir / "segnet-kitti.pth");
  expect_whole_stage_close(kitti, false, store, manifests::SegnetVariant::Kitti);
  Recorded r(kitti.h(), kitti.w(), store, manifests::SegnetVariant::Kitti);
  r.program.write(r.net.input(), kitti.floats("input"));
  r.program.run();
  for (float v : r.program.read(r.out.dc_unc)) ASSERT_EQ(v, 0.0f) << "the KITTI variant's uncertainty is zero";
}

TEST_F(GpuTest, VcnRefusesSizesItCannotTake) {
  EXPECT_THROW(VcnNet::check_size(576, 760), rt::RuntimeError);
  EXPECT_THROW(VcnNet::check_size(64, 768), rt::RuntimeError);  // pyramid pooling needs 2x2 at 1/64
  EXPECT_NO_THROW(VcnNet::check_size(576, 768));
}

}  // namespace
}  // namespace dytanvo::test
