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

  // Softmax inside the (2R+1)^2 window around the maximum, clipped at the plane's border, as sums
  // of e = exp(s - m): the flows are sum(e * offset) / sum(e), and the entropy
  // -sum p ln p = ln sum(e) - sum(e (s - m)) / sum(e), one log instead of one per entry (the
  // reference's clamp of p at 1e-9 changes the sum by less than 1e-8).
  float sum = 0.0, sx = 0.0, sy = 0.0, sd = 0.0;
  for (int u = max(bu - R, 0); u <= min(bu + R, K - 1); ++u)
    for (int v = max(bv - R, 0); v <= min(bv + R, K - 1); ++v) {
      const float d = s[u * K + v] - m, e = exp_f32(d);
      sum += e;
      sx += e * float(u - D);
      sy += e * float(v - D);
      sd += e * d;
    }
  float fx = sx / sum, fy = sy / sum;
  const float local = log_f32(sum) - sd / sum;
  // The same over every entry (the global softmax has the same maximum).
  float gsum = 0.0, gd = 0.0;
  for (int i = 0; i < KK; ++i) {
    const float d = s[i] - m, e = exp_f32(d);
    gsum += e;
    gd += e * d;
  }
  const float global = log_f32(gsum) - gd / gsum;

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
