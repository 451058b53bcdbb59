#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
#include "activation.glsl"
// A k x k convolution over the displacement plane of a cost volume, per pixel
// (runtime/ops/displacement_conv.h):
//   y[n, u', v', o, p] = act(sum_{a, b, c} w[o, c, a, b] * x[n, s*u'+a-P, s*v'+b-P, c, p] + bias[o])
// with p the flattened pixel. Workgroup x = the output displacement u' * V' + v' (so which taps
// fall inside the plane is the same for the whole workgroup), workgroup y the block of pixels;
// each invocation computes the CO outputs of PX = 4 consecutive pixels. The displacements vary
// fastest, so the workgroups a CPU thread runs back to back read the same pixels of the input
// (all of its displacements, a few hundred KiB) while they are in cache. With the pixel blocks
// fastest, each output displacement streamed its 9 input displacements from memory again
// (level 4's 107 MB volume took 1.5x the time).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const int KS = 3;   // kernel size
layout(constant_id = 4) const int CO = 16;  // output channels, a multiple of 4
// True (the plane and x's offsets multiples of 4): x's 4 pixels as one RGBA texel, y's as one store.
layout(constant_id = 5) const bool ROWS = false;
layout(constant_id = 6) const uint ACT = 0;  // see activation.glsl
// The input channels, a constant: the channel loop's bound is then known (0.95-0.97x).
layout(constant_id = 7) const uint CIN = 16;
const int PX = 4;
const int CQ = CO / 4;

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
layout(std430, binding = 0) writeonly buffer Out4 { store_t4 y4[]; };  // ROWS
#ifdef DYTANVO_WIDE_STORES
layout(std430, binding = 0) writeonly buffer Out128 { u64vec2 y128[]; };  // ROWS
#endif
layout(binding = 1) uniform samplerBuffer x;   // R32F, or RGBA with ROWS
layout(binding = 2) uniform samplerBuffer w4;  // RGBA: w[o, c, a, b] at texel ((a * KS + b) * C + c) * CQ + o / 4, the bias after them

layout(push_constant) uniform Params {
  uint off_y, off_x, off_w;
  uint U, V, OU, OV;  // input and output displacement extents
  uint plane;            // pixels per displacement and channel
  uint stride, pad;
  uint bstride_y, bstride_x;
  float slope;  // ACT = 2
} p;

void main() {
  vec4 bias[CQ];
  for (int q = 0; q < CQ; ++q) bias[q] = texelFetch(w4, int(p.off_w / 4u + uint(KS * KS) * CIN * uint(CQ)) + q);
  const float slope = p.slope;
  const uint disp = gl_WorkGroupID.x;
  const uint p0 = (gl_WorkGroupID.y * gl_WorkGroupSize.x + gl_LocalInvocationID.x) * uint(PX);
  if (p0 >= p.plane) return;
  const uint n = gl_WorkGroupID.z;
  const int ou = int(disp / p.OV), ov = int(disp % p.OV);
  uint op[PX];
  for (int j = 0; j < PX; ++j) op[j] = min(p0 + uint(j), p.plane - 1u);

  vec4 acc[CO];
  for (int o = 0; o < CO; ++o) acc[o] = vec4(0.0);
  const uint block = CIN * p.plane;  // one displacement's [C, plane]
  const uint wt = p.off_w / 4u;
  for (int a = 0; a < KS; ++a) {
    const int u = ou * int(p.stride) + a - int(p.pad);
    if (u < 0 || u >= int(p.U)) continue;
    for (int b = 0; b < KS; ++b) {
      const int v = ov * int(p.stride) + b - int(p.pad);
      if (v < 0 || v >= int(p.V)) continue;
      uint ix = p.off_x + n * p.bstride_x + uint(u * int(p.V) + v) * block;
      uint iw = wt + uint(a * KS + b) * CIN * uint(CQ);
      for (uint c = 0; c < CIN; ++c, ix += p.plane, iw += uint(CQ)) {
        vec4 xv;
        if (ROWS) {
          xv = texelFetch(x, int((ix + p0) / 4u));
        } else {
          for (int j = 0; j < PX; ++j) xv[j] = texelFetch(x, int(ix + op[j])).x;
        }
        for (int q = 0; q < CQ; ++q) {
          const vec4 wq = texelFetch(w4, int(iw) + q);
          for (int i = 0; i < 4; ++i) acc[4 * q + i] += wq[i] * xv;
        }
      }
    }
  }

  const uint yb = p.off_y + n * p.bstride_y + disp * uint(CO) * p.plane + p0;
  for (int o = 0; o < CO; ++o) {
    const vec4 v = activate(acc[o] + bias[o / 4][o % 4], ACT, slope);
    if (ROWS) {
#ifdef DYTANVO_WIDE_STORES
      y128[(yb + uint(o) * p.plane) / 4u] = wide2(v);
#else
      y4[(yb + uint(o) * p.plane) / 4u] = store_t4(v);
#endif
    } else {
      for (int j = 0; j < PX; ++j)
        if (p0 + uint(j) < p.plane) y[yb + uint(o) * p.plane + uint(j)] = store_t(v[j]);
    }
  }
}
