#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
// resize: bilinear or nearest interpolation of NCHW views. One invocation per output pixel
// and block of CB channels (grid: pixels along x, channel blocks along y, batch items along
// z), so the table lookups and index arithmetic are shared by the block's channels. The per-axis
// source indices and weights come from a host-built table (runtime/ops/resize.cpp), so the
// index conventions match PyTorch exactly. Epilogue: * multiply, then + add.
// Bilinear: w_y0 * (w_x0 * v00 + w_x1 * v01) + w_y1 * (w_x0 * v10 + w_x1 * v11), every tap
// multiplied even at weight 0 (so NaN/Inf spread as they do in PyTorch).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const uint MODE = 1;  // 0 nearest, 1 bilinear
layout(constant_id = 4) const bool ADD = false;  // + the add input (a constant: see conv2d.comp's HAS_BIAS)

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
layout(std430, binding = 1) readonly buffer In { store_t x[]; };
layout(std430, binding = 2) readonly buffer Table { vec4 tab[]; };  // always fp32 (exact indices); [OW] x entries, then [OH] y entries
layout(std430, binding = 3) readonly buffer Add { store_t r[]; };

layout(push_constant) uniform Params {
  uint off_y, off_x, off_t, off_r;
  uint C, CB, H, W, OH, OW;
  uint bstride_x, bstride_y, bstride_r;
  float mul;
} p;

void main() {
  const uint pix = gl_GlobalInvocationID.x;
  const uint plane = p.OH * p.OW;
  if (pix >= plane) return;
  const uint n = gl_WorkGroupID.z;
  const uint c0 = gl_WorkGroupID.y * p.CB;
  const uint c1 = min(c0 + p.CB, p.C);
  const uint oy = pix / p.OW;
  const uint ox = pix - oy * p.OW;
  const uint t0 = p.off_t >> 2;
  const vec4 tx = tab[t0 + ox];
  const vec4 ty = tab[t0 + p.OW + oy];
  const uint HW = p.H * p.W;
  uint xi = p.off_x + n * p.bstride_x + c0 * HW;
  uint yi = p.off_y + n * p.bstride_y + c0 * plane + pix;
  uint ri = p.off_r + n * p.bstride_r + c0 * plane + pix;
  const uint r0 = uint(ty.x) * p.W, r1 = uint(ty.y) * p.W;
  const uint x0 = uint(tx.x), x1 = uint(tx.y);
  for (uint c = c0; c < c1; ++c, xi += HW, yi += plane, ri += plane) {
    float v;
    if (MODE == 0u) {
      v = float(x[xi + r0 + x0]);
    } else {
      const float a = tx.z * float(x[xi + r0 + x0]) + tx.w * float(x[xi + r0 + x1]);
      const float b = tx.z * float(x[xi + r1 + x0]) + tx.w * float(x[xi + r1 + x1]);
      v = ty.z * a + ty.w * b;
    }
    v *= p.mul;
    if (ADD) v += float(r[ri]);
    y[yi] = store_t(v);
  }
}
