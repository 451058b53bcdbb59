#include "dytanvo/eval/geometry.h"

#include <cmath>
#include <stdexcept>

#include <Eigen/LU>

namespace dytanvo {
namespace {

// Sums in NumPy's order for short vectors (left to right), so rounding matches the reference.
double sum_of_squares3(double a, double b, double c) { return a * a + b * b + c * c; }
double norm4(const Eigen::Vector4d& q) { return std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]); }

// Below this angle SciPy switches to a Taylor series for sin/θ-type factors.
constexpr double kSmallAngle = 1e-3;

}  // namespace

Eigen::Vector4d rotvec_to_quat(const Eigen::Vector3d& r) {
  const double theta = std::sqrt(sum_of_squares3(r[0], r[1], r[2]));
  const double scale = theta <= kSmallAngle ? 0.5 - theta * theta / 48 + std::pow(theta, 4.0) / 3840
                                            : std::sin(theta / 2) / theta;
  return {scale * r[0], scale * r[1], scale * r[2], std::cos(theta / 2)};
}

Eigen::Matrix3d quat_to_matrix_unnormalised(const Eigen::Vector4d& q) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  const double x2 = x * x, y2 = y * y, z2 = z * z, w2 = w * w;
  const double xy = x * y, zw = z * w, xz = x * z, yw = y * w, yz = y * z, xw = x * w;
  Eigen::Matrix3d R;
  R << x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw),
       2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw),
       2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2;
  return R;
}

Eigen::Matrix3d quat_to_matrix(const Eigen::Vector4d& q) {
  const double n = norm4(q);
  if (!(n > 0)) throw std::invalid_argument("quaternion with zero norm");
  return quat_to_matrix_unnormalised(q / n);
}

Eigen::Vector4d matrix_to_quat(const Eigen::Matrix3d& R) {
  const double trace = R(0, 0) + R(1, 1) + R(2, 2);
  // SciPy picks the largest of (R00, R11, R22, trace), first one on ties, for stability.
  const double decision[4] = {R(0, 0), R(1, 1), R(2, 2), trace};
  int choice = 0;
  for (int c = 1; c < 4; ++c)
    if (decision[c] > decision[choice]) choice = c;
  Eigen::Vector4d q;
  if (choice == 3) {
    q << R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1), 1 + trace;
  } else {
    const int i = choice, j = (i + 1) % 3, k = (j + 1) % 3;
    q[i] = 1 - trace + 2 * R(i, i);
    q[j] = R(j, i) + R(i, j);
    q[k] = R(k, i) + R(i, k);
    q[3] = R(k, j) - R(j, k);
  }
  return q / norm4(q);
}

Eigen::Vector3d quat_to_rotvec(const Eigen::Vector4d& q_in) {
  const Eigen::Vector4d q = q_in[3] < 0 ? Eigen::Vector4d(-q_in) : q_in;
  const double angle = 2 * std::atan2(std::sqrt(sum_of_squares3(q[0], q[1], q[2])), q[3]);
  const double scale = angle <= kSmallAngle ? 2 + angle * angle / 12 + 7 * std::pow(angle, 4.0) / 2880
                                            : angle / std::sin(angle / 2);
  return {scale * q[0], scale * q[1], scale * q[2]};
}

Eigen::Matrix3d rotvec_to_matrix(const Eigen::Vector3d& rotvec) { return quat_to_matrix_unnormalised(rotvec_to_quat(rotvec)); }
Eigen::Vector3d matrix_to_rotvec(const Eigen::Matrix3d& R) { return quat_to_rotvec(matrix_to_quat(R)); }

Eigen::Matrix4d motion_to_transform(const Vector6d& motion) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = rotvec_to_matrix(motion.tail<3>());
  T.topRightCorner<3, 1>() = motion.head<3>();
  return T;
}

Vector6d transform_to_motion(const Eigen::Matrix4d& T) {
  Vector6d motion;
  motion << T.topRightCorner<3, 1>(), matrix_to_rotvec(T.topLeftCorner<3, 3>());
  return motion;
}

Eigen::Matrix4d pose_to_transform(const PoseQuat& pose) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = quat_to_matrix(pose.quat);
  T.topRightCorner<3, 1>() = pose.position;
  return T;
}

PoseQuat transform_to_pose(const Eigen::Matrix4d& T) {
  return {T.topRightCorner<3, 1>(), matrix_to_quat(T.topLeftCorner<3, 3>())};
}

std::vector<Eigen::Matrix4d> poses_to_transforms(const std::vector<PoseQuat>& poses) {
  std::vector<Eigen::Matrix4d> transforms;
  transforms.reserve(poses.size());
  for (const PoseQuat& pose : poses) transforms.push_back(pose_to_transform(pose));
  return transforms;
}

std::vector<PoseQuat> transforms_to_poses(const std::vector<Eigen::Matrix4d>& transforms) {
  std::vector<PoseQuat> poses;
  poses.reserve(transforms.size());
  for (const Eigen::Matrix4d& T : transforms) poses.push_back(transform_to_pose(T));
  return poses;
}

Eigen::Matrix4d camera_frame_change() {
  Eigen::Matrix4d camT;
  camT << 0, 0, 1, 0,
          1, 0, 0, 0,
          0, 1, 0, 0,
          0, 0, 0, 1;
  return camT;
}

Matrix34d segnet_motion(const Motion& motion) {
  const Eigen::Matrix4d camT = camera_frame_change();
  const Eigen::Matrix4d P = camT.transpose() * motion_to_transform(motion) * camT;
  return P.topRows<3>();
}

// The reference conjugates with a general inverse of the permutation; it is its transpose.
Eigen::Matrix4d camera_to_ned(const Eigen::Matrix4d& camera_pose) {
  const Eigen::Matrix4d Q = camera_frame_change();
  return Q * camera_pose * Q.transpose();
}

Eigen::Matrix4d ned_to_camera(const Eigen::Matrix4d& ned_pose) {
  const Eigen::Matrix4d Q = camera_frame_change();
  return Q.transpose() * ned_pose * Q;
}

std::vector<Eigen::Matrix4d> camera_frame_transforms(const std::vector<PoseQuat>& ned_poses) {
  std::vector<Eigen::Matrix4d> transforms;
  transforms.reserve(ned_poses.size());
  for (const PoseQuat& pose : ned_poses) transforms.push_back(ned_to_camera(pose_to_transform(pose)));
  return transforms;
}

std::vector<PoseQuat> compose_trajectory(const std::vector<Motion>& motions) {
  std::vector<Eigen::Matrix4d> poses{Eigen::Matrix4d::Identity()};
  poses.reserve(motions.size() + 1);
  for (const Motion& motion : motions) poses.push_back(poses.back() * motion_to_transform(motion));
  return transforms_to_poses(poses);
}

std::vector<Motion> poses_to_motions(const std::vector<PoseQuat>& poses) {
  const std::vector<Eigen::Matrix4d> transforms = poses_to_transforms(poses);
  std::vector<Motion> motions;
  for (std::size_t i = 0; i + 1 < transforms.size(); ++i)
    motions.push_back(transform_to_motion(transforms[i].inverse() * transforms[i + 1]).cast<float>());
  return motions;
}

}  // namespace dytanvo
