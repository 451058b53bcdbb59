#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
// softmax over channels: one invocation per (group g, pixel) of a batch item, three passes
// over the K channels k * G + g: the maximum (NaN propagates, as PyTorch's vectorised max
// does), e = exp(x - max) stored to the output with their sum, then e / sum. Inputs with
// +Inf, or only -Inf, give NaN like PyTorch (Inf - Inf). exp: exp_log.glsl.
// WEIGHTED: the output has G channels, out[g] = sum_k softmax_k * v[k * G + g] (the third pass
// recomputes e instead of storing it), accumulated in order k = 0, 1, ... as PyTorch's sum does.
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const bool WEIGHTED = false;

layout(std430, binding = 0) buffer Out { store_t y[]; };
layout(std430, binding = 1) readonly buffer In { store_t x[]; };
layout(std430, binding = 2) readonly buffer Values { store_t v[]; };  // WEIGHTED

layout(push_constant) uniform Params {
  uint off_y, off_x;
  uint off_v;  // WEIGHTED (else unused)
  uint K, G, plane;
  uint bstride_x, bstride_y, bstride_v;
} p;

#include "exp_log.glsl"

void main() {
  const uint idx = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * gl_WorkGroupSize.x +
                   gl_LocalInvocationID.x;
  if (idx >= p.G * p.plane) return;
  const uint n = gl_WorkGroupID.z;
  const uint g = idx / p.plane;
  const uint pix = idx - g * p.plane;
  const uint step = p.G * p.plane;
  const uint xb = p.off_x + n * p.bstride_x + g * p.plane + pix;
  const uint yb = p.off_y + n * p.bstride_y + g * p.plane + pix;
  float m = -kInf;
  for (uint k = 0; k < p.K; ++k) {
    const float v = float(x[xb + k * step]);
    if (v > m || isnan(v)) m = v;
  }
  float sum = 0.0;
  if (WEIGHTED) {
    for (uint k = 0; k < p.K; ++k) sum += exp_f32(float(x[xb + k * step]) - m);
    const uint vb = p.off_v + n * p.bstride_v + g * p.plane + pix;
    float acc = 0.0;
    for (uint k = 0; k < p.K; ++k) acc += exp_f32(float(x[xb + k * step]) - m) / sum * float(v[vb + k * step]);
    y[p.off_y + n * p.bstride_y + g * p.plane + pix] = store_t(acc);
    return;
  }
  for (uint k = 0; k < p.K; ++k) {
    const float e = exp_f32(float(x[xb + k * step]) - m);
    y[yb + k * step] = store_t(e);
    sum += e;
  }
  for (uint k = 0; k < p.K; ++k) y[yb + k * step] = store_t(float(y[yb + k * step]) / sum);
}
