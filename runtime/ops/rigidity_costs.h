// rigidity_costs: SegNet's rigidity cost maps (spec/segnet.md §6.2, §6.4) on its nearest-sampled
// grid of h x w points (h = floor(H * scale), w = floor(W * scale); scale = 128 / H in SegNet).
// Per point: p0 = the pixel, p1 = the pixel + flow, both scaled to raw-image pixels, tau =
// exp(-dchange), and under the camera geometry of the pass (RigidityGeometry) the homography
// residuals (mcost00, mcost01), the Sampson error (mcost1), the parallax-direction cost (mcost2),
// the 3-D angle costs (mcost3, mcost4); written as the segmentation head takes them, in its
// order and with its multipliers (0.01 (mcost00 + mcost01), 2000 mcost1, mcost2, 30 mcost3,
// mcost4, 0.2 oor, 0.2 dc_unc). Also writes, per point, what depth_points needs.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "runtime/program.h"

namespace dytanvo::rt::ops {

// The pass's camera geometry, float32 (as the reference holds it), 3x3 matrices row-major.
struct RigidityGeometry {
  std::array<float, 9> Kinv{}, Kinv_n{};  // inverse intrinsics of frame t and t+1
  std::array<float, 9> H01{}, H01_inv{};  // K R Kinv_n and its inverse
  std::array<float, 9> F{};               // Ex^T, Ex = R^T [t]x
  std::array<float, 9> R{};               // AA2R of the rotation
  std::array<float, 3> t{};               // unit translation
  std::array<float, 2> epipole{};         // (K t)[0:2] / (1e-9 + (K t)_z)
  float sign_tz = 0;                      // sign(t_z), 0 at 0
  float scale_x = 1, scale_y = 1;         // raw pixels per input pixel
  static constexpr int kWords = 64;       // packed size (shaders/rigidity_geometry.glsl)
  std::vector<float> pack() const;
};

// Throws unless `geometry` is an fp32 tensor of at least RigidityGeometry::kWords elements.
void expect_rigidity_geometry(const std::string& op, const Tensor& geometry);

// The grid's per-point values rigidity_costs writes for depth_points: p0.x, p0.y, p1.x, p1.y,
// tau, |P3|, disp, 1 / disp.
inline constexpr int kRigidityPointChannels = 8;

struct RigidityInputs {
  Tensor flow;     // [1, 2, H, W] flow in input pixels
  Tensor oor;      // [1, 1, H, W] out-of-range logit
  Tensor dchange;  // [1, 1, H, W] log depth change (tau = exp(-dchange))
  Tensor dc_unc;   // [1, 1, H, W]
  Tensor disp;     // [1, 1, h, w] inverse depth on the grid
};

// Source row (or column) of each of floor(n * scale) grid entries: F.interpolate's nearest rule
// with a float scale factor, min(floor(float(d) * float(1 / scale)), n - 1).
std::vector<int> nearest_scale_indices(int n, double scale);

// `geometry`: fp32 [1, 1, 1, >= RigidityGeometry::kWords] (rewritten by the host per pass);
// `costs`: [1, 7, h, w] (a channel view of the head input); `points`: [1, 8, h, w].
void rigidity_costs(Program& program, const std::string& name, const RigidityInputs& in, double scale,
                    const Tensor& geometry, const Tensor& costs, const Tensor& points);

}  // namespace dytanvo::rt::ops
