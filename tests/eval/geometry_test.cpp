// se(3)/SE(3) conversions against exact known values and the NumPy reference (eval_ref.py).
#include <cmath>
#include <random>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "dytanvo/eval/geometry.h"
#include "eval_test_util.h"

namespace dytanvo {
namespace {

using testing::closeRel;
using testing::expected;

constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3d rotationAboutAxis(int axis, double angle) { return rotvec_to_matrix(Eigen::Vector3d::Unit(axis) * angle); }

TEST(Quaternion, IdentityTakesTheTraceBranch) {
  EXPECT_EQ(matrix_to_quat(Eigen::Matrix3d::Identity()), Eigen::Vector4d(0, 0, 0, 1));
}

TEST(Quaternion, HalfTurnsTakeTheDiagonalBranches) {
  // diag(1,-1,-1) etc.: the largest diagonal entry picks the component that is exactly 1.
  for (int axis = 0; axis < 3; ++axis) {
    Eigen::Matrix3d R = -Eigen::Matrix3d::Identity();
    R(axis, axis) = 1;
    Eigen::Vector4d want = Eigen::Vector4d::Zero();
    want[axis] = 1;
    EXPECT_EQ(matrix_to_quat(R), want) << "axis " << axis;
  }
}

TEST(Quaternion, TieBetweenDiagonalAndTraceTakesTheFirst) {
  // A quarter turn about x: d = (1, 0, 0, 1); argmax picks R00, which gives the same rotation.
  Eigen::Matrix3d R;
  R << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  const Eigen::Vector4d q = matrix_to_quat(R);
  EXPECT_DOUBLE_EQ(q[0], std::sqrt(0.5));
  EXPECT_DOUBLE_EQ(q[3], std::sqrt(0.5));
  EXPECT_EQ(q[1], 0);
  EXPECT_EQ(q[2], 0);
}

TEST(Quaternion, NoSignCanonicalisation) {
  // -3 rad about z: the z branch keeps q_z > 0, so w comes out negative (SciPy does the same).
  const Eigen::Vector4d q = matrix_to_quat(rotationAboutAxis(2, -3.0));
  EXPECT_NEAR(q[2], std::sin(1.5), 1e-15);
  EXPECT_NEAR(q[3], -std::cos(1.5), 1e-15);
  // The rotation vector route keeps the opposite sign; both describe the same rotation.
  const Eigen::Vector4d from_rotvec = rotvec_to_quat(Eigen::Vector3d(0, 0, -3.0));
  EXPECT_NEAR(from_rotvec[2], -std::sin(1.5), 1e-15);
  EXPECT_NEAR(quat_to_rotvec(q)[2], -3.0, 1e-14);
}

TEST(Quaternion, AllBranchesMatchTheNumpyReference) {
  for (const auto& c : expected()["rotations"]) {
    Eigen::Matrix3d R;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) R(r, k) = c["matrix"][r][k].get<double>();
    const Eigen::Vector3d rotvec(c["rotvec"][0].get<double>(), c["rotvec"][1].get<double>(), c["rotvec"][2].get<double>());
    const Eigen::Matrix3d R_cpp = rotvec_to_matrix(rotvec);
    const Eigen::Vector4d q = matrix_to_quat(R);
    const Eigen::Vector3d back = quat_to_rotvec(q);
    const Eigen::Vector4d q_rotvec = rotvec_to_quat(rotvec);
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) EXPECT_TRUE(closeRel(R_cpp(r, k), R(r, k), 1e-12, 1e-15)) << c["rotvec"];
    for (int i = 0; i < 4; ++i) EXPECT_TRUE(closeRel(q[i], c["quat"][i].get<double>(), 1e-12, 1e-15)) << c["rotvec"];
    for (int i = 0; i < 4; ++i) EXPECT_TRUE(closeRel(q_rotvec[i], c["quat_from_rotvec"][i].get<double>(), 1e-12, 1e-15));
    for (int i = 0; i < 3; ++i) EXPECT_TRUE(closeRel(back[i], c["rotvec_back"][i].get<double>(), 1e-9, 1e-12)) << c["rotvec"];
  }
}

TEST(Quaternion, MatrixRoundTripNearZeroAndPi) {
  for (double angle : {0.0, 1e-12, 1e-8, 1e-4, 1e-3, 1.0000001e-3, 0.5, kPi - 1e-3, kPi - 1e-7, kPi}) {
    for (int axis = 0; axis < 3; ++axis) {
      Eigen::Vector3d rotvec = Eigen::Vector3d(0.3, -0.5, 0.8).normalized() * angle;
      rotvec[axis] *= -1;
      const Eigen::Matrix3d R = rotvec_to_matrix(rotvec);
      const Eigen::Matrix3d R_back = quat_to_matrix(matrix_to_quat(R));
      EXPECT_LT((R - R_back).cwiseAbs().maxCoeff(), 1e-14) << "angle " << angle;
      EXPECT_NEAR(matrix_to_quat(R).norm(), 1.0, 1e-15);
      EXPECT_LT((R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-15);
    }
  }
}

TEST(Quaternion, FromQuatNormalises) {
  const Eigen::Vector4d q(0.1, -0.2, 0.3, 0.9);
  EXPECT_LT((quat_to_matrix(q * 3.7) - quat_to_matrix(q.normalized())).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_THROW(quat_to_matrix(Eigen::Vector4d::Zero()), std::invalid_argument);
}

TEST(Motion, RoundTripThroughTransform) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> uniform(-1, 1);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d axis = Eigen::Vector3d(uniform(rng), uniform(rng), uniform(rng)).normalized();
    // Angles spread over (0, π), including the Taylor-series range.
    const double angle = k % 4 == 0 ? std::pow(10.0, -2 - (k % 9)) : (kPi - 1e-6) * (uniform(rng) + 1) / 2;
    Vector6d m;
    m << uniform(rng) * 3, uniform(rng) * 3, uniform(rng) * 3, axis * angle;
    const Vector6d back = transform_to_motion(motion_to_transform(m));
    EXPECT_LT((back - m).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, 1 / (kPi - angle))) << m.transpose();
  }
}

TEST(Motion, RotvecAtThePiBoundaryStaysAtPi) {
  Vector6d m;
  m << 1, 2, 3, 0, kPi, 0;
  const Vector6d back = transform_to_motion(motion_to_transform(m));
  EXPECT_NEAR(back.tail<3>().norm(), kPi, 1e-12);
  EXPECT_NEAR(std::abs(back[4]), kPi, 1e-12);
}

TEST(Motion, SegnetConjugationPermutesAxes) {
  Motion m;
  m << 1.0f, 2.0f, 3.0f, 0.1f, -0.2f, 0.3f;
  const Matrix34d P = segnet_motion(m);
  EXPECT_EQ(P.col(3), Eigen::Vector3d(2, 3, 1));  // (ty, tz, tx)
  Eigen::Matrix3d C;
  C << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  const Eigen::Matrix3d R = motion_to_transform(m).topLeftCorner<3, 3>();
  EXPECT_LT((P.leftCols<3>() - C.transpose() * R * C).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Motion, CameraToNedAndBack) {
  Eigen::Matrix4d A = motion_to_transform(Vector6d((Vector6d() << 0.5, -1, 2, 0.2, 0.1, -0.3).finished()));
  const Eigen::Matrix4d N = camera_to_ned(A);
  EXPECT_EQ(Eigen::Vector3d(N.topRightCorner<3, 1>()), Eigen::Vector3d(2, 0.5, -1));  // (z, x, y) of the camera frame
  EXPECT_LT((ned_to_camera(N) - A).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Trajectory, CameraFrameTransformsReexpressEveryPose) {
  std::vector<Motion> motions(2);
  motions[0] << 2, 0, 0, 0, 0, 0;  // NED x: forward
  motions[1] << 0, 1, 0.5, 0.1, -0.2, 0.3;
  const std::vector<PoseQuat> poses = compose_trajectory(motions);
  const std::vector<Eigen::Matrix4d> camera = camera_frame_transforms(poses);
  ASSERT_EQ(camera.size(), 3u);
  EXPECT_EQ(camera[0], Eigen::Matrix4d::Identity());
  EXPECT_EQ(Eigen::Vector3d(camera[1].topRightCorner<3, 1>()), Eigen::Vector3d(0, 0, 2));  // camera z: forward
  for (std::size_t i = 0; i < poses.size(); ++i)
    EXPECT_LT((camera_to_ned(camera[i]) - pose_to_transform(poses[i])).cwiseAbs().maxCoeff(), 1e-15) << "pose " << i;
}

TEST(Trajectory, ComposeStartsAtIdentityAndMultipliesOnTheRight) {
  std::vector<Motion> motions(3);
  motions[0] << 1, 0, 0, 0, 0, static_cast<float>(kPi / 2);
  motions[1] << 1, 0, 0, 0, 0, 0;
  motions[2] << 0, 0, 0, 0, 0, 0;
  const std::vector<PoseQuat> poses = compose_trajectory(motions);
  ASSERT_EQ(poses.size(), 4u);
  EXPECT_EQ(poses[0].position, Eigen::Vector3d::Zero());
  EXPECT_EQ(poses[0].quat, Eigen::Vector4d(0, 0, 0, 1));
  // After turning left by 90° the second step goes along +y of the world.
  EXPECT_NEAR(poses[2].position.x(), 1, 1e-7);
  EXPECT_NEAR(poses[2].position.y(), 1, 1e-7);
  EXPECT_NEAR(poses[3].quat[2], std::sqrt(0.5), 1e-7);
}

TEST(Trajectory, PosesToMotionsInvertsCompose) {
  std::vector<Motion> motions;
  for (int k = 0; k < 20; ++k) {
    Motion m;
    m << 0.1f * k, -0.05f, 0.2f, 0.01f * k, -0.02f, 0.03f;
    motions.push_back(m);
  }
  const std::vector<Motion> back = poses_to_motions(compose_trajectory(motions));
  ASSERT_EQ(back.size(), motions.size());
  for (std::size_t i = 0; i < motions.size(); ++i) EXPECT_LT((back[i] - motions[i]).cwiseAbs().maxCoeff(), 2e-6f) << i;
}

}  // namespace
}  // namespace dytanvo
