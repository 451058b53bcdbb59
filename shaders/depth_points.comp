#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
#include "exp_log.glsl"
// Depth contrast and pseudo 3-D points (runtime/ops/depth_points.h; segnet.md §6.5 steps 5-6,
// §6.6 steps 1-2), one invocation per grid point, after the medians: 3 ln(med_ratio p3dmag /
// disp) as the head takes it, and X0 = depth Kinv p0, X1 = R (depth / tau) Kinv_n p1 with the
// depth clamped to [median / 10, median * 10].
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;

layout(std430, binding = 0) writeonly buffer LogRatio { store_t log_ratio[]; };  // [1, h, w] view
layout(std430, binding = 1) writeonly buffer Xs { store_t xs[]; };              // [6, h, w]: X0, then X1
layout(std430, binding = 2) readonly buffer Points { store_t points[]; };       // rigidity_costs' [8, h, w]
layout(std430, binding = 3) readonly buffer Medians { store_t medians[]; };     // disp, p3dmag, depth
layout(std430, binding = 4) readonly buffer Geometry { float g[]; };
#include "rigidity_geometry.glsl"

layout(push_constant) uniform Params {
  uint off_log_ratio, off_xs, off_points, off_medians, off_g;
  uint n;
} p;

void main() {
  const uint i = gl_GlobalInvocationID.x;
  if (i >= p.n) return;
  const uint n = p.n, at = p.off_points + i;
  const vec3 p0 = vec3(float(points[at]), float(points[at + n]), 1.0);
  const vec3 p1 = vec3(float(points[at + 2u * n]), float(points[at + 3u * n]), 1.0);
  const float tau = float(points[at + 4u * n]), p3dmag = float(points[at + 5u * n]);
  const float disp = float(points[at + 6u * n]), inv_disp = float(points[at + 7u * n]);
  const float med_disp = float(medians[p.off_medians]), med_p3dmag = float(medians[p.off_medians + 1u]);
  const float med_depth = float(medians[p.off_medians + 2u]);
  const float med_ratio = med_disp / med_p3dmag;
  log_ratio[p.off_log_ratio + i] = store_t(3.0 * log_f32(med_ratio * p3dmag / disp));

  const float depth = clamp(inv_disp, med_depth / 10.0, med_depth * 10.0);
  const uint g0 = p.off_g;
  const vec3 X0 = depth * mat_vec(geometry_mat3(g0 + kKinv), p0);
  const vec3 X1 = mat_vec(geometry_mat3(g0 + kRot), (depth / tau) * mat_vec(geometry_mat3(g0 + kKinvN), p1));
  const uint o = p.off_xs + i;
  xs[o] = store_t(X0.x);
  xs[o + n] = store_t(X0.y);
  xs[o + 2u * n] = store_t(X0.z);
  xs[o + 3u * n] = store_t(X1.x);
  xs[o + 4u * n] = store_t(X1.y);
  xs[o + 5u * n] = store_t(X1.z);
}
