// The segmentation network's camera geometry for one pose pass (spec/segnet.md §6.1, §6.3, §6.4;
// pipeline.md §9), on the host: the VO motion through se2SE and the NED -> camera conjugation,
// OpenCV's Rodrigues, kornia's angle-axis matrix, the essential-type matrix, and the inverse
// intrinsics, in the precisions the reference uses (float64 up to Rodrigues, float32 after).
// Only these few numbers cross to the device per pass; the cost maps are computed there.
#pragma once

#include <array>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "dytanvo/input/camera.h"
#include "runtime/ops/rigidity_costs.h"

namespace dytanvo {

// What SegNet reads from its intrinsics list (§1.4, §6.1): f = fx for both axes (quirk 10), the
// principal point, and the raw-pixels-per-input-pixel factors W_raw / W_seg, H_raw / H_seg.
struct SegnetCamera {
  float f = 0, cx = 0, cy = 0;
  float scale_x = 1, scale_y = 1;
};
SegnetCamera segnet_camera(const Intrinsics& k, cv::Size raw, cv::Size segnet);

// kornia 0.5.3's angle_axis_to_rotation_matrix in float32 (w = aa / (theta + 1e-6); the first-order
// form where theta^2 <= 1e-6), row-major.
std::array<float, 9> angle_axis_matrix(const std::array<float, 3>& aa);
// cv::Rodrigues of a 3x3 matrix (float64), rounded to float32 as SegNet does.
std::array<float, 3> rodrigues_vector(const Eigen::Matrix3d& R);

// The rigidity costs' geometry for a pass whose pose output (times pose_norm, NED) is `motion`.
rt::ops::RigidityGeometry rigidity_geometry(const SegnetCamera& camera, const std::array<float, 6>& motion);

}  // namespace dytanvo
