// The evaluator against the NumPy implementation of the spec (eval_ref.py, 1e-6 relative) and
// against exact known cases.
#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include <limits>

#include "dytanvo/eval/evaluation.h"
#include "dytanvo/eval/trajectory_io.h"
#include "eval_test_util.h"

namespace dytanvo {
namespace {

using testing::closeRel;
using testing::expected;
using testing::fixture;

void expectMetricsMatch(const EvaluationResult& r, const nlohmann::json& want) {
  EXPECT_EQ(r.num_frames, want["num_frames"].get<std::size_t>());
  EXPECT_TRUE(closeRel(r.ate.ate, want["ate"].get<double>())) << "ATE";
  EXPECT_TRUE(closeRel(r.ate.scale, want["ate_scale"].get<double>())) << "ATE scale";
  EXPECT_TRUE(closeRel(r.rescale_factor, want["scale"].get<double>())) << "rescale";
  EXPECT_TRUE(closeRel(r.rpe.rotation, want["rpe_rot"].get<double>())) << "RPE rotation";
  EXPECT_TRUE(closeRel(r.rpe.translation, want["rpe_trans"].get<double>())) << "RPE translation";
  EXPECT_EQ(r.rpe.num_pairs, want["rpe_pairs"].get<std::size_t>());
  EXPECT_TRUE(closeRel(r.kitti.rotation_deg_per_m, want["kitti_r"].get<double>())) << "KITTI r";
  EXPECT_TRUE(closeRel(r.kitti.translation_ratio, want["kitti_t"].get<double>())) << "KITTI t";
  testing::expectPosesClose(r.ate.est_aligned, want["est_aligned"], 1e-9);
}

void expectMotionsMatch(const std::vector<Motion>& actual, const nlohmann::json& want) {
  ASSERT_EQ(actual.size(), want.size());
  for (std::size_t i = 0; i < actual.size(); ++i)
    for (int c = 0; c < 6; ++c) EXPECT_TRUE(closeRel(actual[i][c], want[i][c].get<double>(), 1e-6, 1e-9)) << i << "," << c;
}

// The whole ground-truth path of the pipeline on one fixture case.
void checkPipelineCase(const std::string& name, GtFormat format, const std::string& gt_file, bool kitti_lengths) {
  const auto& want = expected()[name];
  const GroundTruth gt = read_ground_truth(fixture(gt_file), format);
  const std::vector<Motion> est_motions = read_motions(fixture(name + "_est_motions.txt"));
  EvaluationOptions options;
  options.kitti_lengths = kitti_lengths;
  options.rpe.seed = want["seed"].get<std::uint64_t>();
  const MotionEvaluation run = evaluate_motions(gt.poses, est_motions, options);
  expectMotionsMatch(run.gt_motions, want["gt_motions"]);
  expectMotionsMatch(run.scaled_motions, want["scaled_motions"]);
  testing::expectPosesClose(run.est_poses, want["est_poses"], 1e-9);
  expectMetricsMatch(run.result, want);
}

TEST(ReferenceParity, CircleTartanAirAllPairs) { checkPipelineCase("circle", GtFormat::TartanAir, "circle_gt.txt", false); }
TEST(ReferenceParity, FigureEightTumRandomPairs) { checkPipelineCase("figure8", GtFormat::Tum, "figure8_gt.tum", false); }
TEST(ReferenceParity, KittiThreeByFourLongSegments) { checkPipelineCase("kitti", GtFormat::Kitti, "kitti_gt.txt", true); }

TEST(ReferenceParity, AirDosDirectEvaluationWithGlobalScale) {
  const GroundTruth gt = read_ground_truth(fixture("airdos_gt.txt"), GtFormat::AirDos);
  const std::vector<PoseQuat> est = read_tartan_air_poses(fixture("airdos_est.txt"));
  expectMetricsMatch(evaluate_trajectory(gt.poses, est), expected()["airdos_direct"]);
}

TEST(PythonRandom, MatchesCPython) {
  for (const auto& c : expected()["python_random"]) {
    PythonRandom random(c["seed"].get<std::uint64_t>());
    const auto n = c["n"].get<std::int64_t>();
    for (const auto& draw : c["draws"]) EXPECT_EQ(random.randint(0, n - 1), draw.get<std::int64_t>()) << "seed " << c["seed"];
  }
}

TEST(Rpe, PairSelection) {
  EXPECT_EQ(rpe_pairs(99, 10000, 1).size(), 99u * 99u);  // all pairs below sqrt(max_pairs)
  EXPECT_EQ(rpe_pairs(100, 10000, 1).size(), 10000u);    // random from 100 poses on
  EXPECT_EQ(rpe_pairs(100, 10000, 4), rpe_pairs(100, 10000, 4));
  EXPECT_EQ(rpe_pairs(150, 0, 1).size(), 150u * 150u);  // 0: every pair
}

// A smooth 3-D trajectory of n poses (NED convention), rotating as it goes.
std::vector<PoseQuat> helix(int n) {
  std::vector<Motion> motions;
  for (int k = 0; k + 1 < n; ++k) {
    Motion m;
    m << 0.5f, 0.02f * std::sin(0.3f * k), 0.01f, 0.001f, 0.002f * std::cos(0.1f * k), 0.05f;
    motions.push_back(m);
  }
  return compose_trajectory(motions);
}

TEST(KnownValues, IdenticalTrajectoriesHaveZeroError) {
  const std::vector<PoseQuat> gt = helix(120);
  EvaluationOptions options;
  options.rpe.seed = 1;
  const EvaluationResult r = evaluate_trajectory(gt, gt, options);
  EXPECT_NEAR(r.ate.ate, 0, 1e-12);
  EXPECT_NEAR(r.ate.scale, 1, 1e-12);
  EXPECT_NEAR(r.rescale_factor, 1, 1e-12);
  EXPECT_NEAR(r.rpe.translation, 0, 1e-12);
  EXPECT_NEAR(r.rpe.rotation, 0, 1e-7);  // arccos near 1 turns 1e-16 into 1e-8
  EXPECT_NEAR(r.kitti.translation_ratio, 0, 1e-12);
  EXPECT_NEAR(r.kitti.rotation_deg_per_m, 0, 1e-7);
  EXPECT_TRUE(r.rpe.random_pairs);
  EXPECT_EQ(r.rpe.seed, std::optional<std::uint64_t>(1));
}

TEST(KnownValues, StaticTrajectoryGivesNanAteLikeTheReference) {
  // All poses at the origin: the scale is 0/0 in the reference too.
  const std::vector<PoseQuat> still(10);
  EXPECT_TRUE(std::isnan(compute_ate(still, still).ate));
}

TEST(KnownValues, PureScaleAndRigidOffsetVanishAfterAlignment) {
  const std::vector<PoseQuat> gt = helix(60);
  // The estimate: the GT scaled by 0.25 and seen from a rotated, shifted world frame.
  Eigen::Matrix4d world = motion_to_transform(Vector6d((Vector6d() << 3, -2, 1, 0.3, -0.4, 1.2).finished()));
  std::vector<PoseQuat> est;
  for (const PoseQuat& p : gt) {
    Eigen::Matrix4d T = pose_to_transform(p);
    T.topRightCorner<3, 1>() *= 0.25;
    est.push_back(transform_to_pose(world * T));
  }
  const EvaluationResult r = evaluate_trajectory(gt, est);
  EXPECT_NEAR(r.ate.ate, 0, 1e-9);
  EXPECT_NEAR(r.ate.scale, 4, 1e-9);
  EXPECT_NEAR(r.rescale_factor, 4, 1e-9);
  EXPECT_NEAR(r.rpe.translation, 0, 1e-9);
  // The aligned estimate lies on the ground truth.
  for (std::size_t i = 0; i < gt.size(); ++i) EXPECT_LT((r.ate.est_aligned[i].position - gt[i].position).norm(), 1e-9);
}

TEST(KnownValues, ConstantOffsetIsRemovedByTheAlignment) {
  std::vector<PoseQuat> gt(4), est(4);
  const double xs[4] = {0, 1, 1, 0}, ys[4] = {0, 0, 1, 1};
  for (int i = 0; i < 4; ++i) {
    gt[i].position = {xs[i], ys[i], 0};
    est[i].position = {xs[i] + 5, ys[i] - 2, 0.5};
  }
  const AteResult ate = compute_ate(gt, est);
  EXPECT_NEAR(ate.ate, 0, 1e-12);
  EXPECT_NEAR(ate.scale, 1, 1e-12);
  EXPECT_LT((ate.translation - Eigen::Vector3d(5, -2, 0.5)).norm(), 1e-12);
}

TEST(KnownValues, AteOfAKnownError) {
  // Symmetric ±e errors along z on a planar square do not move the alignment, so the
  // ATE is exactly e.
  std::vector<PoseQuat> gt(4), est(4);
  const double xs[4] = {0, 2, 2, 0}, ys[4] = {0, 0, 2, 2}, dz[4] = {0.1, -0.1, 0.1, -0.1};
  for (int i = 0; i < 4; ++i) {
    gt[i].position = {xs[i], ys[i], 0};
    est[i].position = {xs[i], ys[i], dz[i]};
  }
  EXPECT_NEAR(compute_ate(gt, est).ate, 0.1, 1e-12);
}

TEST(KnownValues, PerFrameScaleAlignmentInFloat32) {
  Motion gt, est;
  gt << 3, 4, 0, 0.1f, 0.2f, 0.3f;   // |t| = 5
  est << 0.6f, 0, 0.8f, -0.1f, 0, 0;  // |t| = 1
  const std::vector<Motion> scaled = per_frame_scale_alignment({gt}, {est});
  EXPECT_FLOAT_EQ(scaled[0][0], 3.0f);
  EXPECT_FLOAT_EQ(scaled[0][2], 4.0f);
  EXPECT_EQ(scaled[0].tail<3>(), est.tail<3>());
  // A zero estimated step is not guarded, as in the reference.
  Motion zero = Motion::Zero();
  EXPECT_TRUE(std::isnan(per_frame_scale_alignment({gt}, {zero})[0][0]));
}

TEST(KnownValues, ShortSequencesGiveNanKittiMetric) {
  const std::vector<PoseQuat> gt = helix(5);  // 2 m of path: no 5 m segment
  const EvaluationResult r = evaluate_trajectory(gt, gt);
  EXPECT_TRUE(std::isnan(r.kitti.rotation_deg_per_m));
  EXPECT_TRUE(std::isnan(r.kitti.translation_ratio));
  EXPECT_EQ(r.kitti.num_segments, 0u);
  const nlohmann::json j = metrics_json(r);
  EXPECT_TRUE(j["kitti_t_err"].is_null());
  EXPECT_FALSE(j["ate"].is_null());
}

TEST(Errors, LengthMismatchAndTooFewPairs) {
  try {
    evaluate_trajectory(helix(10), helix(11));
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("POSEFILE_LENGTH_ILLEGAL"), std::string::npos);
  }
  EXPECT_THROW(evaluate_motions(helix(10), std::vector<Motion>(10, Motion::Ones())), std::invalid_argument);
  const std::vector<Eigen::Matrix4d> one{Eigen::Matrix4d::Identity()};
  EXPECT_THROW(compute_rpe(one, one), std::invalid_argument);
}

// A NaN pose gives a NaN error, never a number: std::max(-1, NaN) would clip it to an angle of
// 180 degrees.
TEST(Rpe, NaNPoseGivesNaNNotAnAngle) {
  std::vector<Eigen::Matrix4d> gt(3, Eigen::Matrix4d::Identity()), est = gt;
  est[1](0, 0) = std::numeric_limits<double>::quiet_NaN();
  RpeOptions options;
  options.max_pairs = 0;
  const RpeResult r = compute_rpe(gt, est, options);
  EXPECT_TRUE(std::isnan(r.rotation)) << r.rotation;
  const RpeResult clean = compute_rpe(gt, gt, options);
  EXPECT_EQ(clean.rotation, 0.0);
}

TEST(MetricsJson, HasTheReportedFields) {
  const auto& want = expected()["circle"];
  EvaluationOptions options;
  options.rpe.seed = 11;
  const MotionEvaluation run = evaluate_motions(read_tartan_air_poses(fixture("circle_gt.txt")),
                                               read_motions(fixture("circle_est_motions.txt")), options);
  const auto dir = testing::scratchDir();
  write_metrics_json(dir / "metrics.json", run.result);
  std::ifstream in(dir / "metrics.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_TRUE(closeRel(j["ate"].get<double>(), want["ate"].get<double>()));
  EXPECT_TRUE(closeRel(j["kitti_t_err"].get<double>(), want["kitti_t"].get<double>()));
  EXPECT_EQ(j["num_frames"].get<int>(), 60);
  EXPECT_EQ(j["rpe_pairs"].get<int>(), 3600);
  EXPECT_FALSE(j["rpe_random_pairs"].get<bool>());
  EXPECT_TRUE(j["rpe_seed"].is_null());
  for (const char* key : {"ate_scale", "scale", "rpe_rot_rad", "rpe_rot_deg", "rpe_trans", "kitti_r_err_deg_per_m",
                          "kitti_segment_lengths_m", "kitti_segments"})
    EXPECT_TRUE(j.contains(key)) << key;
}

}  // namespace
}  // namespace dytanvo
