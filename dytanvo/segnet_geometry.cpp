#include "dytanvo/segnet_geometry.h"

#include <cmath>

#include <Eigen/Dense>
#include <opencv2/calib3d.hpp>

#include "dytanvo/eval/geometry.h"

namespace dytanvo {
namespace {

using Mat3f = std::array<float, 9>;

// Row-major float32 products in the order a 3x3 matmul sums them.
Mat3f mul(const Mat3f& a, const Mat3f& b) {
  Mat3f c{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) c[i * 3 + j] = a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
  return c;
}
Mat3f transposed(const Mat3f& a) {
  return {a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8]};
}
// The inverse, computed in float64 and rounded (the reference inverts in float32 with LAPACK; both
// are within a few float32 ulps of the exact inverse).
Mat3f inverse(const Mat3f& a) {
  Eigen::Matrix3d m;
  for (int i = 0; i < 9; ++i) m(i / 3, i % 3) = a[i];
  const Eigen::Matrix3d inv = m.inverse();
  Mat3f r{};
  for (int i = 0; i < 9; ++i) r[i] = float(inv(i / 3, i % 3));
  return r;
}
// inv([[f, 0, cx], [0, f, cy], [0, 0, 1]]) in float32.
Mat3f inverse_pinhole(float f, float cx, float cy) {
  return {1.0f / f, 0.0f, -cx / f, 0.0f, 1.0f / f, -cy / f, 0.0f, 0.0f, 1.0f};
}

}  // namespace

SegnetCamera segnet_camera(const Intrinsics& k, cv::Size raw, cv::Size segnet) {
  return {float(k.fx), float(k.cx), float(k.cy), float(double(raw.width) / segnet.width),
          float(double(raw.height) / segnet.height)};
}

std::array<float, 9> angle_axis_matrix(const std::array<float, 3>& aa) {
  const float rx = aa[0], ry = aa[1], rz = aa[2];
  const float theta2 = rx * rx + ry * ry + rz * rz;
  if (!(theta2 > 1e-6f)) return {1.0f, -rz, ry, rz, 1.0f, -rx, -ry, rx, 1.0f};
  const float theta = std::sqrt(theta2);
  const float wx = rx / (theta + 1e-6f), wy = ry / (theta + 1e-6f), wz = rz / (theta + 1e-6f);
  const float c = std::cos(theta), s = std::sin(theta), k = 1.0f - c;
  return {c + wx * wx * k,      wx * wy * k - wz * s, wy * s + wx * wz * k,
          wz * s + wx * wy * k, c + wy * wy * k,      -wx * s + wy * wz * k,
          -wy * s + wx * wz * k, wx * s + wy * wz * k, c + wz * wz * k};
}

std::array<float, 3> rodrigues_vector(const Eigen::Matrix3d& R) {
  cv::Mat m(3, 3, CV_64F), v;
  for (int i = 0; i < 9; ++i) m.at<double>(i / 3, i % 3) = R(i / 3, i % 3);
  cv::Rodrigues(m, v);
  return {float(v.at<double>(0)), float(v.at<double>(1)), float(v.at<double>(2))};
}

rt::ops::RigidityGeometry rigidity_geometry(const SegnetCamera& camera, const std::array<float, 6>& motion) {
  const Matrix34d P = segnet_motion(Motion(Eigen::Map<const Eigen::Matrix<float, 6, 1>>(motion.data())));
  rt::ops::RigidityGeometry g;
  const std::array<float, 3> rot = rodrigues_vector(P.leftCols<3>());
  const float t0 = float(P(0, 3)), t1 = float(P(1, 3)), t2 = float(P(2, 3));
  const float norm = std::sqrt(t0 * t0 + t1 * t1 + t2 * t2);  // zero translation: NaN, as the reference (quirk 20)
  g.t = {t0 / norm, t1 / norm, t2 / norm};
  g.R = angle_axis_matrix(rot);
  const Mat3f skew{0.0f, -g.t[2], g.t[1], g.t[2], 0.0f, -g.t[0], -g.t[1], g.t[0], 0.0f};
  g.F = transposed(mul(transposed(g.R), skew));
  g.Kinv = inverse_pinhole(camera.f, camera.cx, camera.cy);
  g.Kinv_n = g.Kinv;  // Kinv_n is built from intr[12] = fx: the same matrix (§6.1)
  const Mat3f K = inverse(g.Kinv);
  g.H01 = mul(mul(K, g.R), g.Kinv_n);
  g.H01_inv = inverse(g.H01);
  const float e0 = K[0] * g.t[0] + K[1] * g.t[1] + K[2] * g.t[2];
  const float e1 = K[3] * g.t[0] + K[4] * g.t[1] + K[5] * g.t[2];
  const float e2 = K[6] * g.t[0] + K[7] * g.t[1] + K[8] * g.t[2];
  g.epipole = {e0 / (1e-9f + e2), e1 / (1e-9f + e2)};
  g.sign_tz = g.t[2] > 0 ? 1.0f : g.t[2] < 0 ? -1.0f : 0.0f;
  g.scale_x = camera.scale_x;
  g.scale_y = camera.scale_y;
  return g;
}

}  // namespace dytanvo
