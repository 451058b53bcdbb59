#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
#include "exp_log.glsl"
// rigidmask's flow_reg (runtime/ops/flow_regression.h): for one hypothesis k of one pixel, the
// truncated soft-argmax of its K x K displacement scores and both entropies. One invocation per
// (hypothesis, pixel) of a batch item; the scores are read once into registers.
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const int D = 4;  // displacements -D..D per axis
layout(constant_id = 4) const int R = 3;  // the window's half size
layout(constant_id = 5) const bool ADD = false;  // add the up-sampled flow to every hypothesis
const int K = 2 * D + 1;
const int KK = K * K;

layout(std430, binding = 0) writeonly buffer Flow { store_t flow[]; };
layout(std430, binding = 1) writeonly buffer Entropy { store_t ent[]; };
layout(binding = 2) uniform samplerBuffer cost;  // R32F
layout(binding = 3) uniform samplerBuffer base;  // R32F [N, 2, H, W] (ADD)

layout(push_constant) uniform Params {
  uint off_flow, off_ent, off_cost, off_base;
  uint hyps, plane;  // hypotheses (channels of the volume) and pixels
  uint bstride_flow, bstride_ent, bstride_cost, bstride_base;
  float local_norm, global_norm;  // ln((2R+1)^2) and ln(K^2), in float32
} p;

// sum over the entries of -q * ln(clamp(q, 1e-9, 1 - 1e-9)) (the upper bound is 1.0 in float32).
float entropy_term(float q) { return -q * log_f32(clamp(q, 1e-9, 1.0)); }

void main() {
  const float local_norm = p.local_norm, global_norm = p.global_norm;
  const uint idx = gl_GlobalInvocationID.x;
  if (idx >= p.hyps * p.plane) return;
  const uint n = gl_WorkGroupID.z;
  const uint k = idx / p.plane, pix = idx % p.plane;
  const uint step = p.hyps * p.plane;  // from one displacement's block to the next
  const uint at = p.off_cost + n * p.bstride_cost + k * p.plane + pix;

  float s[KK];
  for (int i = 0; i < KK; ++i) s[i] = texelFetch(cost, int(at + uint(i) * step)).x;
  // The first maximum in flat order (torch.argmax; a NaN counts as the maximum).
  int best = 0;
  for (int i = 1; i < KK; ++i)
    if (s[i] > s[best] || (isnan(s[i]) && !isnan(s[best]))) best = i;
  const int bu = best / K, bv = best % K;
  const float m = s[best];

  // Softmax inside the (2R+1)^2 window around the maximum, clipped at the plane's border.
  float sum = 0.0;
  for (int u = max(bu - R, 0); u <= min(bu + R, K - 1); ++u)
    for (int v = max(bv - R, 0); v <= min(bv + R, K - 1); ++v) sum += exp_f32(s[u * K + v] - m);
  float fx = 0.0, fy = 0.0, local = 0.0;
  for (int u = max(bu - R, 0); u <= min(bu + R, K - 1); ++u)
    for (int v = max(bv - R, 0); v <= min(bv + R, K - 1); ++v) {
      const float q = exp_f32(s[u * K + v] - m) / sum;
      fx += q * float(u - D);
      fy += q * float(v - D);
      local += entropy_term(q);
    }
  // The global softmax over every entry (its maximum is the same).
  float gsum = 0.0;
  for (int i = 0; i < KK; ++i) gsum += exp_f32(s[i] - m);
  float global = 0.0;
  for (int i = 0; i < KK; ++i) global += entropy_term(exp_f32(s[i] - m) / gsum);

  if (ADD) {
    const uint b = p.off_base + n * p.bstride_base + pix;
    fx += texelFetch(base, int(b)).x;
    fy += texelFetch(base, int(b + p.plane)).x;
  }
  const uint f = p.off_flow + n * p.bstride_flow + 2u * k * p.plane + pix;
  flow[f] = store_t(fx);
  flow[f + p.plane] = store_t(fy);
  const uint e = p.off_ent + n * p.bstride_ent + 2u * k * p.plane + pix;
  ent[e] = store_t(local / local_norm);
  ent[e + p.plane] = store_t(global / global_norm);
}
