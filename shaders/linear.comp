#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
#include "activation.glsl"
// linear: y[n, o] = act(sum_k x[n, k] * W[o, k] + b[o]). A workgroup owns OPG consecutive
// outputs of one batch item; its OPG x KS lanes are (output o_local = lane % OPG, K split
// ks = lane / OPG). Lane (o, ks) sums the k-quads kq = ks, ks + KS, ... with one vec4 weight
// load each (the packing puts 4 consecutive k of one output together, outputs of a quad row
// adjacent) and four x loads that every lane of the same ks shares (uniform when KS = 1).
// With KS > 1 the partial sums of each output are added in shared memory after one barrier.
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const uint KS = 8;
layout(constant_id = 4) const uint OPG = 8;  // outputs per workgroup
// The activation (0 none, 1 ReLU, 2 LeakyReLU), a specialization constant (see conv2d.comp's ACT).
layout(constant_id = 5) const uint ACT = 0;

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
// Input and weights come through texel buffers: on CPU drivers a texel fetch is one gather (or
// four plain loads for an RGBA texel), a storage-buffer load in a loop a loop over the lanes.
layout(binding = 1) uniform samplerBuffer x;
layout(binding = 2) uniform samplerBuffer wt4;  // RGBA texels: [IN/4][OUTP][4]
layout(std430, binding = 3) readonly buffer Bias { store_t bias[]; };

layout(push_constant) uniform Params {
  uint off_y, off_x, off_w, off_b;
  uint IN, OUT, OUTP;
  uint bstride_x, bstride_y;
  float slope;  // LeakyReLU's (ACT = 2)
} p;

shared float partial[OPG * KS];

void main() {
  const uint lane = gl_LocalInvocationID.x;
  const uint ol = KS == 1u ? lane : lane % OPG, ks = KS == 1u ? 0u : lane / OPG;
  const uint o = gl_WorkGroupID.x * OPG + ol;  // < OUTP: padded columns are zero
  const uint n = gl_WorkGroupID.y;
  const uint xb = p.off_x + n * p.bstride_x;
  const uint oc = min(o, p.OUT - 1u);  // lanes past OUT read a valid column
  const uint kq_count = (p.IN + 3u) / 4u;
  float acc0 = 0.0, acc1 = 0.0;
  for (uint kq = ks; kq < kq_count; kq += KS) {
    const vec4 wv = texelFetch(wt4, int((p.off_w >> 2) + kq * p.OUTP + oc));
    const uint k = kq * 4u;
    // Past IN the weights are zero padding; x is read at a clamped index and replaced by 0
    // so that an Inf/NaN in the last element does not leak in through 0 * Inf.
    const float x0 = texelFetch(x, int(xb + k)).x;
    const float x1 = k + 1u < p.IN ? texelFetch(x, int(xb + min(k + 1u, p.IN - 1u))).x : 0.0;
    const float x2 = k + 2u < p.IN ? texelFetch(x, int(xb + min(k + 2u, p.IN - 1u))).x : 0.0;
    const float x3 = k + 3u < p.IN ? texelFetch(x, int(xb + min(k + 3u, p.IN - 1u))).x : 0.0;
    acc0 = fma(x0, wv.x, acc0);
    acc1 = fma(x1, wv.y, acc1);
    acc0 = fma(x2, wv.z, acc0);
    acc1 = fma(x3, wv.w, acc1);
  }
  float s = acc0 + acc1;
  if (KS > 1u) {
    partial[lane] = s;
    barrier();
    if (ks != 0u) return;
    s = 0.0;
    for (uint j = 0; j < KS; ++j) s += partial[j * OPG + ol];
  }
  if (o >= p.OUT) return;
  float v = s + float(bias[p.off_b + o]);
  v = activate(v, ACT, p.slope);
  y[p.off_y + n * p.bstride_y + o] = store_t(v);
}
