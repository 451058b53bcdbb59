#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
#include "activation.glsl"
// PWC-Net cost volume (matching-pwc.md §4), kernel 1, stride 1, max displacement D:
//   out[n, (dy+D)*K + (dx+D), y, x] = (1/C) * sum_k a[n,k,y,x] * b[n,k,y+dy,x+dx],  K = 2D+1,
// b taken as zero outside the map (the product is still formed, so Inf*0 gives NaN as in
// the reference's zero-padded buffers). Optional LeakyReLU / ReLU epilogue.
// Workgroup y = dy + D; each invocation computes the K dx values of PX adjacent pixels of one
// row, reading a window of PX + 2D values of b per channel (register blocking).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const int D = 4;
layout(constant_id = 4) const int PX = 4;
// True: b (f2) is stored in channel quads, [n][c/4][h][w][4] (C a multiple of 4), as the warp
// writes it then: its window is one RGBA fetch per pixel and quad instead of 4 gathers, and the
// sums are carried (written back through a masked blend on lavapipe) once per quad.
layout(constant_id = 5) const bool B_QUADS = false;
// True (PX = 4, rows of whole texels: W, the plane and a's offsets multiples of 4): a is read
// through an RGBA view, the PX pixels of a channel as one texel (a per-lane RGBA fetch costs
// about as much as one of the 4 gathers it replaces on lavapipe).
layout(constant_id = 6) const bool A_ROWS = false;
// True (PX = 4, whole rows of whole texels, y's offsets multiples of 4): each displacement's PX
// outputs are one store (on lavapipe one loop over the lanes instead of 4; the _wide variant
// writes them as two 64-bit words, see storage.glsl).
layout(constant_id = 7) const bool Y_ROWS = false;
// The activation (0 none, 1 ReLU, 2 LeakyReLU), a specialization constant (see conv2d.comp's ACT).
layout(constant_id = 8) const uint ACT = 0;
const int K = 2 * D + 1;
const int WIN = PX + 2 * D;

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
layout(std430, binding = 0) writeonly buffer Out4 { store_t4 y4[]; };  // Y_ROWS
#ifdef DYTANVO_WIDE_STORES
layout(std430, binding = 0) writeonly buffer Out128 { u64vec2 y128[]; };  // Y_ROWS
#endif
// Per-lane reads through texel buffers: branch-free gathers on CPU drivers (see conv2d.comp).
layout(binding = 1) uniform samplerBuffer a;  // R32F, or RGBA with A_ROWS
layout(binding = 2) uniform samplerBuffer b;  // R32F, or RGBA with B_QUADS

layout(push_constant) uniform Params {
  uint off_y, off_a, off_b;  // element offsets
  uint C, H, W;
  uint tiles;  // ceil(W / PX): pixel tiles per row
  uint bstride_y, bstride_a, bstride_b;
  float slope;  // LeakyReLU's (ACT = 2)
} p;

// a's PX pixels of the channel plane starting at element `plane_start` (see A_ROWS).
vec4 a_row(uint plane_start, const uint oa[PX]) {
  if (A_ROWS) return texelFetch(a, int((plane_start + oa[0]) / 4u));
  vec4 v = vec4(0.0);
  for (int j = 0; j < min(PX, 4); ++j) v[j] = texelFetch(a, int(plane_start + oa[j])).x;
  return v;
}

void main() {
  const uint t = gl_GlobalInvocationID.x;
  if (t >= p.H * p.tiles) return;
  const uint n = gl_WorkGroupID.z;
  const int dy = int(gl_WorkGroupID.y) - D;
  const int row = int(t / p.tiles);
  const int x0 = int(t % p.tiles) * PX;
  const int H = int(p.H), W = int(p.W);
  const uint plane = p.H * p.W;

  // Pixel offsets of a (clamped at the right edge) and of b's window (clamped, with validity).
  uint oa[PX];
  for (int j = 0; j < PX; ++j) oa[j] = uint(row * W + min(x0 + j, W - 1));
  const int rb = row + dy;
  const bool row_ok = rb >= 0 && rb < H;
  const int rbc = clamp(rb, 0, H - 1);
  // Out-of-range b values are loaded from a clamped address and masked to +0.0 with an AND
  // (no branch, no select around the load; NaN/Inf there cannot leak in).
  uint ob[WIN], keep[WIN];
  for (int j = 0; j < WIN; ++j) {
    const int xb = x0 - D + j;
    keep[j] = (row_ok && xb >= 0 && xb < W) ? 0xffffffffu : 0u;
    ob[j] = uint(rbc * W + clamp(xb, 0, W - 1));
  }

  float acc[PX * K];
  for (int i = 0; i < PX * K; ++i) acc[i] = 0.0;

  uint ia = p.off_a + n * p.bstride_a;
  uint ib = p.off_b + n * p.bstride_b;
  if (B_QUADS) {
    ib /= 4u;  // a texel index
    for (uint k = 0; k < p.C; k += 4u, ia += 4u * plane, ib += plane) {
      vec4 va[PX], vb[WIN];
      if (A_ROWS) {
        for (uint c = 0; c < 4u; ++c) {
          const vec4 pixels = a_row(ia + c * plane, oa);
          for (int j = 0; j < PX; ++j) va[j][c] = pixels[j];
        }
      } else {
        for (int j = 0; j < PX; ++j)
          for (uint c = 0; c < 4u; ++c) va[j][c] = texelFetch(a, int(ia + c * plane + oa[j])).x;
      }
      for (int j = 0; j < WIN; ++j) vb[j] = uintBitsToFloat(floatBitsToUint(texelFetch(b, int(ib + ob[j]))) & uvec4(keep[j]));
      for (int j = 0; j < PX; ++j)
        for (int i = 0; i < K; ++i) acc[j * K + i] += dot(va[j], vb[j + i]);
    }
  }
  for (uint k = 0; !B_QUADS && k < p.C; ++k, ia += plane, ib += plane) {
    float va[PX], vb[WIN];
    if (A_ROWS) {
      const vec4 pixels = a_row(ia, oa);
      for (int j = 0; j < PX; ++j) va[j] = pixels[j];
    } else {
      for (int j = 0; j < PX; ++j) va[j] = texelFetch(a, int(ia + oa[j])).x;
    }
    for (int j = 0; j < WIN; ++j) vb[j] = uintBitsToFloat(floatBitsToUint(texelFetch(b, int(ib + ob[j])).x) & keep[j]);
    for (int j = 0; j < PX; ++j)
      for (int i = 0; i < K; ++i) acc[j * K + i] = fma(va[j], vb[j + i], acc[j * K + i]);
  }

  const float cf = float(p.C);
  const float slope = p.slope;  // read before the first store (see conv2d.comp's cout_g)
  const uint yb = p.off_y + n * p.bstride_y + uint(dy + D) * uint(K) * plane + uint(row * W);
  if (Y_ROWS) {
    for (int i = 0; i < K; ++i) {
      vec4 v = vec4(acc[i], acc[K + i], acc[2 * K + i], acc[3 * K + i]) / cf;
      v = activate(v, ACT, slope);
      const uint at = (yb + uint(i) * plane + uint(x0)) / 4u;
#ifdef DYTANVO_WIDE_STORES
      y128[at] = wide2(v);
#else
      y4[at] = store_t4(v);
#endif
    }
    return;
  }
  for (int j = 0; j < PX; ++j) {
    if (x0 + j >= W) break;
    for (int i = 0; i < K; ++i) {
      float v = acc[j * K + i] / cf;
      v = activate(v, ACT, slope);
      y[yb + uint(i) * plane + uint(x0 + j)] = store_t(v);
    }
  }
}
