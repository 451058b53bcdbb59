// SegNet.forward's rigidity cost maps and DytanVO's mask post-processing (spec/segnet.md §6.1-§6.6,
// pipeline.md §8.4) against the PyTorch model written from the spec (tests/reference/
// segnet_head_ref.py), on the head fixture's forward_VCN and MiDaS outputs at 576x768 (grid
// 128x170, raw frames 640x480): the host geometry of the pass, the head's 14 scaled input maps,
// the logits, the raw-size probabilities and the quarter mask the next pose pass reads.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <opencv2/imgproc.hpp>

#include "dytanvo/input/mask_postprocess.h"
#include "dytanvo/input/segnet_input.h"
#include "dytanvo/nets/seg_head.h"
#include "dytanvo/rigidity_maps.h"
#include "dytanvo/segnet_geometry.h"
#include "runtime/weights/safetensors.h"
#include "support/test_support.h"

namespace dytanvo::test {
namespace {

namespace fs = std::filesystem;

struct HeadFixture {
  weights::SafetensorsFile file;
  nlohmann::json meta;
  std::vector<float> floats(const std::string& name) const { return f32_tensor(file, name, "head fixture"); }
  std::vector<float> channels(const std::string& name, int c0, int count, int plane) const {
    const auto all = floats(name);
    return {all.begin() + size_t(c0) * plane, all.begin() + size_t(c0 + count) * plane};
  }
};

HeadFixture open_fixture() {
  const fs::path dir = fs::path(NETWORK_FIXTURE_DIR) / "head576";
  std::ifstream meta(dir / "fixture.json");
  return {weights::SafetensorsFile::open(dir / "head.safetensors"), nlohmann::json::parse(meta)};
}

SegnetCamera fixture_camera(const HeadFixture& fx) {
  const auto& k = fx.meta["intrinsics"];
  const Intrinsics intr{k["fx"].get<double>(), k["fx"].get<double>(), k["cx"].get<double>(), k["cy"].get<double>()};
  const cv::Size raw(fx.meta["raw_hw"][1].get<int>(), fx.meta["raw_hw"][0].get<int>());
  const cv::Size seg(fx.meta["size"][1].get<int>(), fx.meta["size"][0].get<int>());
  return segnet_camera(intr, raw, seg);
}

std::array<float, 6> fixture_motion(const HeadFixture& fx) {
  std::array<float, 6> m{};
  for (int i = 0; i < 6; ++i) m[i] = fx.meta["motion"][i].get<float>();
  return m;
}

template <size_t N>
std::vector<float> as_vector(const std::array<float, N>& a) {
  return {a.begin(), a.end()};
}

template <size_t N>
std::array<float, N> as_array(const std::vector<float>& v) {
  std::array<float, N> a{};
  std::copy_n(v.begin(), N, a.begin());
  return a;
}

constexpr float kUlp = 1.0f / (1 << 24);  // float32 unit roundoff

std::array<float, 9> absolute(std::array<float, 9> a) {
  for (float& v : a) v = std::abs(v);
  return a;
}

std::array<float, 9> transposed(const std::array<float, 9>& a) {
  return {a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8]};
}

std::array<float, 9> mul(const std::array<float, 9>& a, const std::array<float, 9>& b) {
  std::array<float, 9> c{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) c[i * 3 + j] = a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
  return c;
}

// The reference's own matrices (teacher forcing): its float32 LAPACK inverses leave junk where K has
// zeros (K[1][0] = -4.6e-5 for an exact 0 with torch 1.13 on Debian), which the homography carries;
// the device kernels are checked against the reference on the reference's geometry.
rt::ops::RigidityGeometry reference_geometry(const HeadFixture& fx) {
  rt::ops::RigidityGeometry g = rigidity_geometry(fixture_camera(fx), fixture_motion(fx));
  g.Kinv = as_array<9>(fx.floats("tap.Kinv"));
  g.Kinv_n = as_array<9>(fx.floats("tap.Kinv_n"));
  g.H01 = as_array<9>(fx.floats("tap.H01"));
  Eigen::Matrix3d h;
  for (int i = 0; i < 9; ++i) h(i / 3, i % 3) = g.H01[i];
  const Eigen::Matrix3d hi = h.inverse();
  for (int i = 0; i < 9; ++i) g.H01_inv[i] = float(hi(i / 3, i % 3));
  g.R = as_array<9>(fx.floats("tap.R"));
  g.F = transposed(as_array<9>(fx.floats("tap.Ex")));
  g.t = as_array<3>(fx.floats("tap.trans"));
  g.epipole = as_array<2>(fx.floats("tap.epipole"));
  return g;
}

TEST(SegnetGeometry, MatchesTheReferencesFloat32Chain) {
  const HeadFixture fx = open_fixture();
  const auto g = rigidity_geometry(fixture_camera(fx), fixture_motion(fx));
  expect_close(as_vector(g.t), fx.floats("tap.trans"), 1e-6, "trans");
  expect_close(as_vector(g.R), fx.floats("tap.R"), 1e-6, "R = AA2R(rot)");
  expect_close(as_vector(g.Kinv), fx.floats("tap.Kinv"), 1e-6, "Kinv");
  // H01 = K R Kinv_n: the same products as the reference's when given its K and Kinv_n (whose
  // LAPACK junk entries we do not reproduce: ours are the exact inverses, rounded).
  // Its third column cancels terms of ~330 down to ~10, so the bound is the float32 product bound:
  // a few ulps of the terms' magnitudes, |K| |R| |Kinv_n|.
  const auto K = as_array<9>(fx.floats("tap.K"));
  const auto Kinv_n = as_array<9>(fx.floats("tap.Kinv_n"));
  const auto H01_ref = fx.floats("tap.H01"), H01 = as_vector(mul(mul(K, g.R), Kinv_n));
  const auto magnitude = mul(mul(absolute(K), absolute(g.R)), absolute(Kinv_n));
  for (int i = 0; i < 9; ++i)
    EXPECT_LE(std::abs(H01[i] - H01_ref[i]), 4 * kUlp * magnitude[i]) << "H01[" << i << "] from the reference's K";
  // Ours, from the exact inverses: within that bound plus what the junk entries carry into the
  // reference's product, |dK R Kinv_n| + |K R dKinv_n|.
  std::array<float, 9> dK{}, dKinv_n{};
  const std::array<float, 9> exact_K{320.0f, 0.0f, 323.5f, 0.0f, 320.0f, 237.75f, 0.0f, 0.0f, 1.0f};
  for (int i = 0; i < 9; ++i) dK[i] = K[i] - exact_K[i], dKinv_n[i] = Kinv_n[i] - g.Kinv_n[i];
  const auto junk_k = absolute(mul(mul(dK, g.R), g.Kinv_n)), junk_kinv = absolute(mul(mul(K, g.R), dKinv_n));
  for (int i = 0; i < 9; ++i)
    EXPECT_LE(std::abs(g.H01[i] - H01_ref[i]), 8 * kUlp * magnitude[i] + junk_k[i] + junk_kinv[i]) << "H01[" << i << "]";
  expect_close(as_vector(g.epipole), fx.floats("tap.epipole"), 1e-6, "epipole");
  const auto ex = fx.floats("tap.Ex");
  const std::vector<float> ex_t{ex[0], ex[3], ex[6], ex[1], ex[4], ex[7], ex[2], ex[5], ex[8]};
  expect_close(as_vector(g.F), ex_t, 1e-6, "F = Ex^T");
}

TEST(SegnetGeometry, AngleAxisBranchesAndRodrigues) {
  // kornia's first-order form below theta^2 = 1e-6, the full form (with theta + 1e-6) above.
  const auto small = angle_axis_matrix({1e-4f, -2e-4f, 3e-4f});
  EXPECT_EQ(small[1], -3e-4f);
  EXPECT_EQ(small[0], 1.0f);
  const auto big = angle_axis_matrix({0.0f, 0.0f, 0.5f});
  const float w = 0.5f / (0.5f + 1e-6f), c = std::cos(0.5f), s = std::sin(0.5f);
  EXPECT_FLOAT_EQ(big[1], w * w * 0.0f - w * s);
  EXPECT_FLOAT_EQ(big[8], c + w * w * (1 - c));
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0, 1, 0)).toRotationMatrix();
  const auto r = rodrigues_vector(R);
  EXPECT_NEAR(r[1], 0.3, 1e-7);
  EXPECT_EQ(rodrigues_vector(Eigen::Matrix3d::Constant(200.0))[0], 0.0f);  // out of [-100, 100): zero, as OpenCV
}

// mcost2 and mcost4 are cosines of directions of vectors that vanish at some points: the parallax
// P2 = q / q_z - p0 (pixels) and P3 = Kinv (q - tau p0). Their float32 rounding is a few ulps of
// the terms they are differences of (|p0|, |p1| ~ 640 px), so the direction, and the cosine, is
// uncertain by that over the vector's length. Per point: that bound (4 ulps of the terms).
struct Conditioning {
  std::vector<double> parallax_direction, motion_direction;
};

Conditioning conditioning(const HeadFixture& fx) {
  const auto p0 = fx.floats("tap.hp0"), p1 = fx.floats("tap.hp1"), tau = fx.floats("tap.tau");
  const auto p2 = fx.floats("tap.mcost00"), p3 = fx.floats("tap.p3dmag");
  const double f = fx.meta["intrinsics"]["fx"].get<double>();
  Conditioning c;
  for (size_t i = 0; i < p2.size(); ++i) {
    const double terms = std::max({std::abs(p0[3 * i]), std::abs(p0[3 * i + 1]), std::abs(p1[3 * i]), std::abs(p1[3 * i + 1])});
    const double delta = 4 * kUlp * (terms + 1.0);
    c.parallax_direction.push_back(2 * delta / p2[i]);
    c.motion_direction.push_back(2 * delta * (1.0 + tau[i]) / f / p3[i]);
  }
  return c;
}

// |gpu - ref| <= 1e-5 max|ref| + bound[i] per element.
void expect_close_bounded(const std::vector<float>& gpu, const std::vector<float>& ref, const std::vector<double>& bound,
                          const std::string& what) {
  ASSERT_EQ(gpu.size(), ref.size()) << what;
  double scale = 0;
  for (float v : ref) scale = std::max(scale, double(std::abs(v)));
  size_t bad = 0, loose = 0;
  for (size_t i = 0; i < ref.size(); ++i) {
    const double err = std::abs(double(gpu[i]) - ref[i]);
    if (err > 1e-5 * scale) ++loose;
    if (err > 1e-5 * scale + bound[i]) {
      if (++bad <= 4) ADD_FAILURE() << what << ": element " << i << " gpu=" << gpu[i] << " ref=" << ref[i]
                                    << " (conditioning bound " << bound[i] << ")";
    }
  }
  EXPECT_EQ(bad, 0u) << what;
  std::printf("%s: %zu of %zu points beyond 1e-5, all within their conditioning bound\n", what.c_str(), loose, ref.size());
}

// The cost maps, head and post-processing of one pass in a program of their own, on the fixture's
// forward_VCN and MiDaS outputs.
class SegCostsParity : public GpuTest {
 protected:
  struct Run {
    std::vector<float> head_input, logits, probabilities, mask;
  };
  Run run(const HeadFixture& fx, const rt::ops::RigidityGeometry& geometry_of_pass) {
    const int H = fx.meta["size"][0], W = fx.meta["size"][1];
    const cv::Size raw(fx.meta["raw_hw"][1].get<int>(), fx.meta["raw_hw"][0].get<int>());
    const auto store = weights::WeightStore::open(fs::path(NETWORK_FIXTURE_DIR) / "vcn256" / "segnet-sf.pth");
    rt::Program program(context(), "seg_costs_parity");
    const auto* midas = fx.file.find("in.midas");
    EXPECT_TRUE(midas);
    RigidityMaps::PairInputs in{program.persistent({1, 2, H / 4, W / 4}, "flow2"),
                                program.persistent({1, 1, H / 4, W / 4}, "oor2"),
                                program.persistent({1, 1, H, W}, "dchange"), program.persistent({1, 1, H, W}, "dc_unc"),
                                program.persistent({1, 1, int(midas->shape[2]), int(midas->shape[3])}, "midas")};
    RigidityMaps maps(program, H, W);
    EXPECT_EQ(maps.grid_height(), 128);
    EXPECT_EQ(maps.grid_width(), 170);
    maps.record_pair(in);
    SegHead head(program, store, maps.grid_height(), maps.grid_width(), H, W);
    maps.record_pass("seg1", head.input());
    const rt::Tensor logits = program.persistent({1, 1, H, W}, "logits");
    head.record(logits);
    const FrameGeometry geometry = plan_geometry(raw, {448, 640}, false);
    const rt::Tensor probs = program.persistent({1, 1, raw.height, raw.width}, "probs");
    const rt::Tensor mask = program.persistent({1, 1, 112, 160}, "mask");
    record_mask_postprocess(program, "seg1", logits, geometry, fx.meta["threshold"].get<float>(), probs, mask);
    program.finalize();
    for (const auto& [t, name] : {std::pair{in.flow2, "in.flow2"}, {in.oor2, "in.oor2"}, {in.dchange, "in.dchange"},
                                  {in.dc_unc, "in.dc_unc"}, {in.midas, "in.midas"}})
      program.write(t, fx.floats(name));
    program.write(maps.geometry(), geometry_of_pass.pack());
    program.run();
    return {program.read(head.input()), program.read(logits), program.read(probs), program.read(mask)};
  }
};

// Teacher-forced on the reference's geometry: every map within 1e-5 of its largest magnitude, the
// two direction cosines within their conditioning bound; the logits, probabilities and mask too.
TEST_F(SegCostsParity, CostMapsLogitsAndMaskMatchPyTorch) {
  const HeadFixture fx = open_fixture();
  const Run r = run(fx, reference_geometry(fx));
  const int plane = 128 * 170;
  const char* names[] = {"0.01 (mcost00 + mcost01)", "2000 mcost1", "mcost2", "30 mcost3", "mcost4", "0.2 oor",
                         "0.2 dc_unc", "3 log_dratio", "X0n", "X1n"};
  const Conditioning cond = conditioning(fx);
  for (int k = 0; k < 10; ++k) {
    const int c0 = k < 8 ? k : 8 + 3 * (k - 8), count = k < 8 ? 1 : 3;
    const std::vector<float> g(r.head_input.begin() + size_t(c0) * plane,
                               r.head_input.begin() + size_t(c0 + count) * plane);
    const auto want = fx.channels("costs_in", c0, count, plane);
    const std::string what = std::string("head input ") + names[k];
    if (k == 2)
      expect_close_bounded(g, want, cond.parallax_direction, what);
    else if (k == 4)
      expect_close_bounded(g, want, cond.motion_direction, what);
    else
      expect_close(g, want, 1e-5, what);
  }
  expect_close(r.logits, fx.floats("fgmask"), 1e-5, "logits");
  expect_close(r.probabilities, fx.floats("post.probs_raw"), 1e-5, "probabilities at the raw size");
  expect_close(r.mask, fx.floats("post.mask"), 0.0, "quarter mask");
}

// With our own host geometry (exact inverses): the issue's probability targets, and the mask.
TEST_F(SegCostsParity, OwnGeometryMeetsTheProbabilityTargets) {
  const HeadFixture fx = open_fixture();
  const Run r = run(fx, rigidity_geometry(fixture_camera(fx), fixture_motion(fx)));
  const auto want = fx.floats("post.probs_raw");
  double sum = 0;
  size_t within = 0, near_threshold = 0;
  const float thr = fx.meta["threshold"].get<float>();
  for (size_t i = 0; i < want.size(); ++i) {
    const double err = std::abs(double(r.probabilities[i]) - want[i]);
    sum += err;
    within += err <= 1e-3;
    near_threshold += std::abs(want[i] - thr) <= 1e-5;
  }
  const double mean = sum / want.size(), fraction = double(within) / want.size();
  std::printf("probabilities: mean |error| %.3g, %.4f %% within 1e-3; %zu pixels within 1e-5 of the threshold\n", mean,
              100 * fraction, near_threshold);
  EXPECT_LE(mean, 1e-4);
  EXPECT_GE(fraction, 0.999);
  if (near_threshold == 0) expect_close(r.mask, fx.floats("post.mask"), 0.0, "quarter mask");
}

// The device post-processing against the host chain (dytanvo/input/mask_postprocess.h, itself
// checked against the reference in tests/input) for the geometries the frames can have: a pure
// crop, KITTI's resize to width 1226 then a crop that must enlarge, a frame smaller than the
// network input, a large one. Smooth random logits at the segmentation size.
TEST_F(SegCostsParity, MaskPostprocessMatchesTheHostChain) {
  struct Case {
    cv::Size raw;
    bool kitti;
  };
  for (const Case c : {Case{{640, 480}, false}, Case{{1241, 376}, true}, Case{{600, 400}, false},
                       Case{{1280, 720}, false}}) {
    const FrameGeometry g = plan_geometry(c.raw, {448, 640}, c.kitti);
    const cv::Size seg = segnet_input_size(c.raw);
    cv::Mat coarse(seg.height / 16, seg.width / 16, CV_32F), logits;
    cv::randn(coarse, 0.0, 3.0);
    cv::resize(coarse, logits, seg, 0, 0, cv::INTER_CUBIC);
    const float thr = 0.7f;
    rt::Program program(context(), "mask_postprocess");
    const rt::Tensor in = program.persistent({1, 1, seg.height, seg.width}, "logits");
    const rt::Tensor probs = program.persistent({1, 1, c.raw.height, c.raw.width}, "probs");
    const rt::Tensor mask = program.persistent({1, 1, 112, 160}, "mask");
    record_mask_postprocess(program, "post", in, g, thr, probs, mask);
    program.finalize();
    program.write(in, std::vector<float>(logits.begin<float>(), logits.end<float>()));
    program.run();
    const cv::Mat want = postprocess_segmentation(logits, g, thr);
    const auto got = program.read(mask);
    // Bilinear weights in float32 here, float64 arithmetic on the host: a few ulps; a flipped
    // raw pixel (probability within an ulp of thr) moves a mask value by at most its weight.
    size_t differ = 0;
    for (size_t i = 0; i < got.size(); ++i) differ += std::abs(got[i] - want.ptr<float>()[i]) > 1e-6f;
    EXPECT_LE(differ, 2u) << size_text(c.raw) << (c.kitti ? " KITTI" : "");
    const auto p = program.read(probs);
    cv::Mat resized;
    cv::resize(logits, resized, c.raw, 0, 0, cv::INTER_LINEAR);
    double worst = 0;
    for (size_t i = 0; i < p.size(); ++i)
      worst = std::max(worst, std::abs(double(p[i]) - 1.0 / (1.0 + std::exp(-double(resized.ptr<float>()[i])))));
    EXPECT_LE(worst, 1e-6) << size_text(c.raw) << ": probabilities against cv::resize + sigmoid";
  }
}

}  // namespace
}  // namespace dytanvo::test
