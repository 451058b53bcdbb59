#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
#include "exp_log.glsl"
// Rigidity cost maps (runtime/ops/rigidity_costs.h; segnet.md §6.2, §6.4): one invocation per
// point of the nearest-sampled grid. The point pair p0 = grid, p1 = grid + flow (both scaled to
// raw pixels), the homography / epipolar / Sampson / parallax costs, scaled as the head takes
// them, and the per-point values the depth-contrast stage needs.
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;

layout(std430, binding = 0) writeonly buffer Costs { store_t costs[]; };    // [7, h, w] view
layout(std430, binding = 1) writeonly buffer Points { store_t points[]; };  // [8, h, w]
layout(std430, binding = 2) readonly buffer Flow { store_t flow[]; };       // [2, H, W] full-resolution pixels
layout(std430, binding = 3) readonly buffer Oor { store_t oor[]; };         // [1, H, W]
layout(std430, binding = 4) readonly buffer Dchange { store_t dchange[]; }; // [1, H, W]
layout(std430, binding = 5) readonly buffer DcUnc { store_t dc_unc[]; };    // [1, H, W]
layout(std430, binding = 6) readonly buffer Disp { store_t disp[]; };       // [1, h, w]
layout(std430, binding = 7) readonly buffer Geometry { float g[]; };        // rigidity_geometry.glsl
layout(std430, binding = 8) readonly buffer Rows { float src_index[]; };    // [h] source rows, then [w] columns
#include "rigidity_geometry.glsl"

layout(push_constant) uniform Params {
  uint off_costs, off_points, off_flow, off_oor, off_dchange, off_dc_unc, off_disp, off_g, off_index;
  uint H, W, h, w;
} p;

float norm2(vec2 v) { return sqrt(v.x * v.x + v.y * v.y); }
float norm3(vec3 v) { return sqrt(v.x * v.x + v.y * v.y + v.z * v.z); }
float sign_of(float v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }

void main() {
  const uint i = gl_GlobalInvocationID.x;
  const uint n = p.h * p.w;
  if (i >= n) return;
  const uint r = i / p.w, c = i - r * p.w;
  const uint sy = uint(src_index[p.off_index + r]), sx = uint(src_index[p.off_index + p.h + c]);
  const uint plane = p.H * p.W, at = sy * p.W + sx;
  const uint g0 = p.off_g;
  const float scale_x = g[g0 + kScaleX], scale_y = g[g0 + kScaleY];
  // hp1o = hp0o + flow first, then both scaled in place (quirk 11).
  const float x = float(sx), y = float(sy);
  const vec3 p0 = vec3(x * scale_x, y * scale_y, 1.0);
  const vec3 p1 = vec3((x + float(flow[p.off_flow + at])) * scale_x, (y + float(flow[p.off_flow + plane + at])) * scale_y, 1.0);
  const float tau = exp_f32(-float(dchange[p.off_dchange + at]));

  const mat3 Kinv = geometry_mat3(g0 + kKinv), Kinv_n = geometry_mat3(g0 + kKinvN);
  const mat3 H01 = geometry_mat3(g0 + kH01), H01_inv = geometry_mat3(g0 + kH01Inv), F = geometry_mat3(g0 + kF);
  const vec3 t = vec3(g[g0 + kTrans], g[g0 + kTrans + 1], g[g0 + kTrans + 2]);
  const vec2 e2 = vec2(g[g0 + kEpipole], g[g0 + kEpipole + 1]);

  const vec3 q = mat_vec(H01, p1);
  const vec3 P3 = mat_vec(Kinv, q - tau * p0);
  const float p3dmag = norm3(P3);
  const vec2 P2 = (q / q.z - p0).xy;
  const float mcost00 = norm2(P2);
  const vec2 n2 = P2 / (1e-9 + mcost00);
  const vec2 de = e2 - p0.xy;
  const vec2 dn = de / (1e-9 + norm2(de));
  const vec3 r0 = mat_vec(H01_inv, p0);
  const float mcost01 = norm2((r0 / r0.z - p1).xy);
  // Sampson error of p0 <-> p1 under F = Ex^T.
  const vec3 x1 = mat_vec(Kinv, p0), x2 = mat_vec(Kinv_n, p1);
  const vec3 l1 = mat_vec(F, x2), l2 = mat_vec_t(F, x1);
  const float a = l1.x * x1.x + l1.y * x1.y + l1.z * x1.z;
  const float mcost1 = a * a / (1e-9 + l1.x * l1.x + l1.y * l1.y + l2.x * l2.x + l2.y * l2.y);
  const float mcost2 = -g[g0 + kSignTz] * (dn.x * n2.x + dn.y * n2.y);
  const float mcost4 = -(t.x * P3.x + t.y * P3.y + t.z * P3.z) / (p3dmag + 1e-9);
  const float mcost3 = sqrt(clamp(1.0 - mcost4 * mcost4, 0.0, 1.0)) * p3dmag * sign_of(mcost4);

  const uint gp = p.h * p.w;
  const uint oc = p.off_costs + i;
  costs[oc] = store_t(0.01 * (mcost00 + mcost01));
  costs[oc + gp] = store_t(2000.0 * mcost1);
  costs[oc + 2u * gp] = store_t(mcost2);
  costs[oc + 3u * gp] = store_t(30.0 * mcost3);
  costs[oc + 4u * gp] = store_t(mcost4);
  costs[oc + 5u * gp] = store_t(0.2 * float(oor[p.off_oor + at]));
  costs[oc + 6u * gp] = store_t(0.2 * float(dc_unc[p.off_dc_unc + at]));

  const float d = float(disp[p.off_disp + i]);
  const uint op = p.off_points + i;
  points[op] = store_t(p0.x);
  points[op + gp] = store_t(p0.y);
  points[op + 2u * gp] = store_t(p1.x);
  points[op + 3u * gp] = store_t(p1.y);
  points[op + 4u * gp] = store_t(tau);
  points[op + 5u * gp] = store_t(p3dmag);
  points[op + 6u * gp] = store_t(d);
  points[op + 7u * gp] = store_t(1.0 / d);
}
