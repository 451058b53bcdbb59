#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
#include "exp_log.glsl"
// rigidmask's optical expansion from a flow field (runtime/ops/affine_expansion.h): per pixel the
// least-squares 2x2 affine map of its zero-padded 3x3 neighbourhood, its scale and fit error.
// One invocation per pixel of a batch item.
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;

layout(std430, binding = 0) writeonly buffer Expansion { store_t expansion[]; };
layout(std430, binding = 1) writeonly buffer Error { store_t error[]; };
layout(std430, binding = 2) writeonly buffer NegLog { store_t neg_log[]; };
layout(binding = 3) uniform samplerBuffer flow;  // R32F [N, 2, H, W]

layout(push_constant) uniform Params {
  uint off_exp, off_err, off_neg_log, off_flow;
  uint H, W;
  uint bstride_exp, bstride_err, bstride_neg_log, bstride_flow;
} p;

void main() {
  const uint pix = gl_GlobalInvocationID.x;
  if (pix >= p.H * p.W) return;
  const uint n = gl_WorkGroupID.z;
  const int y = int(pix / p.W), x = int(pix % p.W);
  const uint plane = p.H * p.W;
  const uint fb = p.off_flow + n * p.bstride_flow;
  const vec2 pc = vec2(x, y);
  const vec2 qc = pc + vec2(texelFetch(flow, int(fb + pix)).x, texelFetch(flow, int(fb + plane + pix)).x);

  // P, Q: the neighbours' reference and target points minus the centre's; a neighbour outside
  // the map is the point (0, 0) in both (zero padding, segnet.md §4).
  vec2 P[9], Q[9];
  for (int k = 0; k < 9; ++k) {
    const int yy = y + k / 3 - 1, xx = x + k % 3 - 1;
    vec2 pr = vec2(0.0), qt = vec2(0.0);
    if (yy >= 0 && yy < int(p.H) && xx >= 0 && xx < int(p.W)) {
      const uint at = fb + uint(yy) * p.W + uint(xx);
      pr = vec2(xx, yy);
      qt = pr + vec2(texelFetch(flow, int(at)).x, texelFetch(flow, int(at + plane)).x);
    }
    P[k] = pr - pc;
    Q[k] = qt - qc;
  }
  // G = P P^T and Q P^T, then A = (Q P^T) G^-1 with the determinant clamped at 1e-10.
  float g00 = 0.0, g01 = 0.0, g10 = 0.0, g11 = 0.0, m00 = 0.0, m01 = 0.0, m10 = 0.0, m11 = 0.0;
  for (int k = 0; k < 9; ++k) {
    g00 += P[k].x * P[k].x;
    g01 += P[k].x * P[k].y;
    g10 += P[k].y * P[k].x;
    g11 += P[k].y * P[k].y;
    m00 += Q[k].x * P[k].x;
    m01 += Q[k].x * P[k].y;
    m10 += Q[k].y * P[k].x;
    m11 += Q[k].y * P[k].y;
  }
  const float det = max(g00 * g11 - g10 * g01, 1e-10);
  const float i00 = g11 / det, i01 = -g01 / det, i10 = -g10 / det, i11 = g00 / det;
  const float a00 = m00 * i00 + m01 * i10, a01 = m00 * i01 + m01 * i11;
  const float a10 = m10 * i00 + m11 * i10, a11 = m10 * i01 + m11 * i11;
  float err = 0.0;
  for (int k = 0; k < 9; ++k) {
    const vec2 r = vec2(a00 * P[k].x + a01 * P[k].y, a10 * P[k].x + a11 * P[k].y) - Q[k];
    err += sqrt(r.x * r.x + r.y * r.y);
  }
  err /= 9.0;
  float e = sqrt(max(abs(a00 * a11 - a10 * a01), 1e-10));
  e = clamp(e, 0.5, 2.0);
  if (err > 0.1) e = 1.0;
  expansion[p.off_exp + n * p.bstride_exp + pix] = store_t(e);
  error[p.off_err + n * p.bstride_err + pix] = store_t(err);
  neg_log[p.off_neg_log + n * p.bstride_neg_log + pix] = store_t(-log_f32(e));
}
