#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
#include "activation.glsl"
// The rigidmask 4-D cost volume fused with its 1x1x1 projection (runtime/ops/correlation4d.h):
//   y[n, u, v, o, row, x] = act(sum_c w[o, c] * LReLU(a[n,c,row,x] * b[n,c,row+v-D,x+u-D]) + bias[o])
// with the product taken as 0 where the b pixel is outside the map. Workgroup x = the
// displacement u * K + v (u the x offset), workgroup y the block of pixel quads; each invocation
// computes the CO outputs of PX = 4 adjacent pixels of one row, so one weight texel serves 4
// output channels of 4 pixels. The displacements vary fastest, so the workgroups a CPU thread
// runs back to back read the same pixels of a and b while they are in cache (with the pixels
// fastest, every displacement read all of both from memory again).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const int D = 4;
layout(constant_id = 4) const int CO = 16;  // output channels, a multiple of 4
// True (W a multiple of 4, a's offsets and batch stride too): a's 4 pixels as one RGBA texel.
layout(constant_id = 5) const bool A_ROWS = false;
// True (W and y's offsets multiples of 4): each output channel's 4 pixels as one store.
layout(constant_id = 6) const bool Y_ROWS = false;
layout(constant_id = 7) const uint ACT = 0;  // see activation.glsl
const int K = 2 * D + 1;
const int PX = 4;
const int CQ = CO / 4;

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
layout(std430, binding = 0) writeonly buffer Out4 { store_t4 y4[]; };  // Y_ROWS
#ifdef DYTANVO_WIDE_STORES
layout(std430, binding = 0) writeonly buffer Out128 { u64vec2 y128[]; };  // Y_ROWS
#endif
layout(binding = 1) uniform samplerBuffer a;   // R32F, or RGBA with A_ROWS
layout(binding = 2) uniform samplerBuffer b;   // R32F
layout(binding = 3) uniform samplerBuffer w4;  // RGBA: w[o, c] at texel c * CQ + o / 4, the bias after them

layout(push_constant) uniform Params {
  uint off_y, off_a, off_b, off_w;
  uint C, H, W;
  uint tiles;  // ceil(W / PX)
  uint bstride_y, bstride_a, bstride_b;
  float cost_slope;  // the LeakyReLU on each product
  float slope;       // the epilogue's (ACT = 2)
} p;

void main() {
  // Uniform reads before the first branch are one load for all lanes (docs/kernels.md#reads).
  vec4 bias[CQ];
  for (int q = 0; q < CQ; ++q) bias[q] = texelFetch(w4, int(p.off_w / 4u + p.C * uint(CQ)) + q);
  const float cost_slope = p.cost_slope, slope = p.slope;
  const uint t = gl_WorkGroupID.y * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
  if (t >= p.H * p.tiles) return;
  const uint n = gl_WorkGroupID.z;
  const int disp = int(gl_WorkGroupID.x);
  const int du = disp / K - D, dv = disp % K - D;
  const int row = int(t / p.tiles);
  const int x0 = int(t % p.tiles) * PX;
  const int H = int(p.H), W = int(p.W);
  const uint plane = p.H * p.W;

  uint oa[PX], ob[PX];
  uvec4 keep_bits = uvec4(0u);
  const int rb = row + dv;
  for (int j = 0; j < PX; ++j) {
    oa[j] = uint(row * W + min(x0 + j, W - 1));
    const int xb = x0 + j + du;
    keep_bits[j] = (rb >= 0 && rb < H && xb >= 0 && xb < W) ? 0xffffffffu : 0u;
    ob[j] = uint(clamp(rb, 0, H - 1) * W + clamp(xb, 0, W - 1));
  }

  vec4 acc[CO];
  for (int o = 0; o < CO; ++o) acc[o] = vec4(0.0);
  uint ia = p.off_a + n * p.bstride_a, ib = p.off_b + n * p.bstride_b;
  const uint wt = p.off_w / 4u;
  for (uint c = 0; c < p.C; ++c, ia += plane, ib += plane) {
    vec4 va, vb;
    if (A_ROWS) {
      va = texelFetch(a, int((ia + oa[0]) / 4u));
    } else {
      for (int j = 0; j < PX; ++j) va[j] = texelFetch(a, int(ia + oa[j])).x;
    }
    for (int j = 0; j < PX; ++j) vb[j] = texelFetch(b, int(ib + ob[j])).x;
    vec4 prod = activate(va * vb, 2u, cost_slope);
    // Outside the map the reference's volume keeps its initial 0, whatever a holds.
    prod = uintBitsToFloat(floatBitsToUint(prod) & keep_bits);
    for (int q = 0; q < CQ; ++q) {
      const vec4 wq = texelFetch(w4, int(wt + c * uint(CQ)) + q);
      for (int i = 0; i < 4; ++i) acc[4 * q + i] += wq[i] * prod;
    }
  }

  const uint yb = p.off_y + n * p.bstride_y + uint(disp * CO) * plane + uint(row * W + x0);
  for (int o = 0; o < CO; ++o) {
    const vec4 v = activate(acc[o] + bias[o / 4][o % 4], ACT, slope);
    if (Y_ROWS) {
#ifdef DYTANVO_WIDE_STORES
      y128[(yb + uint(o) * plane) / 4u] = wide2(v);
#else
      y4[(yb + uint(o) * plane) / 4u] = store_t4(v);
#endif
    } else {
      for (int j = 0; j < PX; ++j)
        if (x0 + j < W) y[yb + uint(o) * plane + uint(j)] = store_t(v[j]);
    }
  }
}
