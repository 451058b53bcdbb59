// Motion vectors, rotations and poses exactly as the reference computes them with SciPy 1.5
// (spec/pipeline.md §9-§11.2). All arithmetic is float64; motions are stored as float32 because
// the pose network emits float32 and the reference keeps them in float32 arrays.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace dytanvo {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix34d = Eigen::Matrix<double, 3, 4>;
// (tx, ty, tz, rx, ry, rz): translation and rotation vector of one frame-to-frame motion.
using Motion = Eigen::Matrix<float, 6, 1>;

// One row of a TartanAir-style pose file: position and quaternion (qx, qy, qz, qw), scalar last.
struct PoseQuat {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector4d quat = Eigen::Vector4d(0, 0, 0, 1);
};

// --- rotations (SciPy 1.5 `Rotation` semantics) ---------------------------------------------

// from_rotvec(r).as_quat(): not normalised afterwards, like SciPy.
Eigen::Vector4d rotvec_to_quat(const Eigen::Vector3d& rotvec);
// as_matrix() of a quaternion used as given (no normalisation).
Eigen::Matrix3d quat_to_matrix_unnormalised(const Eigen::Vector4d& q);
// from_quat(q).as_matrix(): normalises first; throws std::invalid_argument for a zero quaternion.
Eigen::Matrix3d quat_to_matrix(const Eigen::Vector4d& q);
// from_matrix(R).as_quat(): SciPy's branch choice, normalised, no sign canonicalisation.
Eigen::Vector4d matrix_to_quat(const Eigen::Matrix3d& R);
// as_rotvec() of a unit quaternion (flipped to w >= 0 first).
Eigen::Vector3d quat_to_rotvec(const Eigen::Vector4d& q);
Eigen::Matrix3d rotvec_to_matrix(const Eigen::Vector3d& rotvec);
Eigen::Vector3d matrix_to_rotvec(const Eigen::Matrix3d& R);

// --- motions and poses ----------------------------------------------------------------------

// se2SE: (t, rotvec) -> 4x4.
Eigen::Matrix4d motion_to_transform(const Vector6d& motion);
inline Eigen::Matrix4d motion_to_transform(const Motion& motion) { return motion_to_transform(Vector6d(motion.cast<double>())); }
// SE2se: 4x4 -> (t, rotvec) via from_matrix().as_rotvec().
Vector6d transform_to_motion(const Eigen::Matrix4d& T);

// pos_quat2SE / SE2pos_quat.
Eigen::Matrix4d pose_to_transform(const PoseQuat& pose);
PoseQuat transform_to_pose(const Eigen::Matrix4d& T);
std::vector<Eigen::Matrix4d> poses_to_transforms(const std::vector<PoseQuat>& poses);
std::vector<PoseQuat> transforms_to_poses(const std::vector<Eigen::Matrix4d>& transforms);

// §9.2: camTᵀ·se2SE(m)·camT, top 3x4 — the motion re-expressed in the x-right, y-down,
// z-forward camera frame, as the segmentation network takes it.
Matrix34d segnet_motion(const Motion& motion);
// The camera-frame/NED permutation camT = [[0,0,1],[1,0,0],[0,1,0]] as a 4x4.
Eigen::Matrix4d camera_frame_change();

// kitti2tartan / tartan2kitti: re-express a camera-frame (x right, y down, z forward) pose in
// the NED body convention (x forward, y right, z down) the pose network predicts, and back.
Eigen::Matrix4d camera_to_ned(const Eigen::Matrix4d& camera_pose);
Eigen::Matrix4d ned_to_camera(const Eigen::Matrix4d& ned_pose);
// ned_to_camera of every pose: the camera-to-world matrices KITTI's pose files hold.
std::vector<Eigen::Matrix4d> camera_frame_transforms(const std::vector<PoseQuat>& ned_poses);

// §10 motion_ses2pose_quats: P_0 = I, P_{i+1} = P_i·se2SE(m_i); M motions give M+1 poses.
std::vector<PoseQuat> compose_trajectory(const std::vector<Motion>& motions);
// §11.2 pose_quats2motion_ses: inv(P_i)·P_{i+1} as (t, rotvec), rounded to float32.
std::vector<Motion> poses_to_motions(const std::vector<PoseQuat>& poses);

}  // namespace dytanvo
