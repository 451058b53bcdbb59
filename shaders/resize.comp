#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
// resize: bilinear or nearest interpolation of NCHW views. One invocation per output pixel (with
// ROWS, per 4 adjacent output pixels of a row) and block of CB channels (grid: pixels along x,
// channel blocks along y, batch items along z), so the table lookups and index arithmetic are
// shared by the block's channels. The per-axis source indices and weights come from a host-built
// table (runtime/ops/resize.cpp), so the index conventions match PyTorch exactly. Epilogue:
// * multiply, then + add.
// Bilinear: w_y0 * (w_x0 * v00 + w_x1 * v01) + w_y1 * (w_x0 * v10 + w_x1 * v11), every tap
// multiplied even at weight 0 (so NaN/Inf spread as they do in PyTorch).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const uint MODE = 1;  // 0 nearest, 1 bilinear
layout(constant_id = 4) const bool ADD = false;  // + the add input (a constant: see conv2d.comp's HAS_BIAS)
// True (OW, the output's offset and batch stride multiples of 4): 4 pixels per invocation, each
// channel's 4 values one store (on lavapipe a store at per-lane addresses is a loop over the
// lanes, so one loop for 4 values instead of 4).
layout(constant_id = 5) const bool ROWS = false;
const uint PX = ROWS ? 4u : 1u;

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
layout(std430, binding = 0) writeonly buffer Out4 { store_t4 y4[]; };  // ROWS
#ifdef DYTANVO_WIDE_STORES
layout(std430, binding = 0) writeonly buffer Out128 { u64vec2 y128[]; };  // ROWS
#endif
// The input and the add input are read as R32F texels: on lavapipe a storage-buffer load at
// per-lane addresses is a loop over the lanes, a texel fetch one hardware gather.
layout(binding = 1) uniform samplerBuffer x;
layout(std430, binding = 2) readonly buffer Table { vec4 tab[]; };  // always fp32 (exact indices); [OW] x entries, then [OH] y entries
layout(binding = 3) uniform samplerBuffer r;

layout(push_constant) uniform Params {
  uint off_y, off_x, off_t, off_r;
  uint C, CB, H, W, OH, OW;
  uint bstride_x, bstride_y, bstride_r;
  float mul;
} p;

float fetch(uint i) { return texelFetch(x, int(i)).x; }

// Pixel (oy, ox + j) of channel plane xi, its x entry tx[j]; rows r0, r1 and y weights from ty.
float interpolate(uint xi, uint r0, uint r1, vec4 tx, vec4 ty) {
  const uint x0 = uint(tx.x), x1 = uint(tx.y);
  if (MODE == 0u) return fetch(xi + r0 + x0);
  const float a = tx.z * fetch(xi + r0 + x0) + tx.w * fetch(xi + r0 + x1);
  const float b = tx.z * fetch(xi + r1 + x0) + tx.w * fetch(xi + r1 + x1);
  return ty.z * a + ty.w * b;
}

void main() {
  const uint pix = gl_GlobalInvocationID.x * PX;
  const uint plane = p.OH * p.OW;
  if (pix >= plane) return;
  const uint n = gl_WorkGroupID.z;
  const uint c0 = gl_WorkGroupID.y * p.CB;
  const uint c1 = min(c0 + p.CB, p.C);
  const uint oy = pix / p.OW;
  const uint ox = pix - oy * p.OW;
  const uint t0 = p.off_t >> 2;
  vec4 tx[PX];
  for (uint j = 0; j < PX; ++j) tx[j] = tab[t0 + ox + j];
  const vec4 ty = tab[t0 + p.OW + oy];
  const uint HW = p.H * p.W;
  uint xi = p.off_x + n * p.bstride_x + c0 * HW;
  uint yi = p.off_y + n * p.bstride_y + c0 * plane + pix;
  uint ri = p.off_r + n * p.bstride_r + c0 * plane + pix;
  const uint r0 = uint(ty.x) * p.W, r1 = uint(ty.y) * p.W;
  const float mul = p.mul;
  for (uint c = c0; c < c1; ++c, xi += HW, yi += plane, ri += plane) {
    vec4 v;
    for (uint j = 0; j < PX; ++j) {
      v[j] = interpolate(xi, r0, r1, tx[j], ty) * mul;
      if (ADD) v[j] += texelFetch(r, int(ri + j)).x;
    }
    if (!ROWS) {
      y[yi] = store_t(v.x);
    } else {
#ifdef DYTANVO_WIDE_STORES
      y128[yi / 4u] = wide2(v);
#else
      y4[yi / 4u] = store_t4(v);
#endif
    }
  }
}
