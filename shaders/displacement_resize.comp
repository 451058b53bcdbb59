#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
// Bilinear resize (align_corners False) of a cost volume's displacement plane, plus an optional
// addend (runtime/ops/displacement_resize.h). Each displacement's [C, H, W] block is contiguous,
// so an output block is a blend of four input blocks: workgroup x = the output displacement (its
// four sources and weights the same for the whole workgroup), y = the chunk of the block, 4
// consecutive elements per invocation. The displacements vary fastest, so the workgroups a CPU
// thread runs back to back read the same chunk of the input blocks while it is in cache.
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const bool ADD = false;
// True (the block and every offset multiples of 4): 4 elements as one RGBA texel and one store.
layout(constant_id = 4) const bool QUADS = false;

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
layout(std430, binding = 0) writeonly buffer Out4 { store_t4 y4[]; };  // QUADS
layout(binding = 1) uniform samplerBuffer x;    // R32F, or RGBA with QUADS
layout(binding = 2) uniform samplerBuffer add;  // likewise
// Always fp32 (exact indices), from runtime/ops/resize.cpp: [OU] u entries, then [OV] v entries,
// each (i0, i1, w0, w1).
layout(std430, binding = 3) readonly buffer Table { vec4 tab[]; };

layout(push_constant) uniform Params {
  uint off_y, off_x, off_add, off_tab;
  uint V, OU, OV;
  uint block;  // elements per displacement: C * H * W
  uint bstride_y, bstride_x, bstride_add;
} p;

vec4 fetch4(uint at, uint e0) {
  if (QUADS) return texelFetch(x, int((at + e0) / 4u));
  vec4 v;
  for (int j = 0; j < 4; ++j) v[j] = texelFetch(x, int(at + min(e0 + uint(j), p.block - 1u))).x;
  return v;
}

void main() {
  const uint disp = gl_WorkGroupID.x;
  const uint ou = disp / p.OV, ov = disp % p.OV;
  const vec4 tu = tab[p.off_tab / 4u + ou], tv = tab[p.off_tab / 4u + p.OU + ov];
  const uint u0 = uint(tu.x), u1 = uint(tu.y), v0 = uint(tv.x), v1 = uint(tv.y);
  const uint e0 = (gl_WorkGroupID.y * gl_WorkGroupSize.x + gl_LocalInvocationID.x) * 4u;
  if (e0 >= p.block) return;
  const uint n = gl_WorkGroupID.z;
  const uint xb = p.off_x + n * p.bstride_x;
  const vec4 a00 = fetch4(xb + (u0 * p.V + v0) * p.block, e0), a01 = fetch4(xb + (u0 * p.V + v1) * p.block, e0);
  const vec4 a10 = fetch4(xb + (u1 * p.V + v0) * p.block, e0), a11 = fetch4(xb + (u1 * p.V + v1) * p.block, e0);
  vec4 r = tu.z * (tv.z * a00 + tv.w * a01) + tu.w * (tv.z * a10 + tv.w * a11);
  const uint yb = p.off_y + n * p.bstride_y + disp * p.block + e0;
  if (ADD) {
    const uint ab = p.off_add + n * p.bstride_add + disp * p.block;
    if (QUADS) {
      r += texelFetch(add, int((ab + e0) / 4u));
    } else {
      for (int j = 0; j < 4; ++j) r[j] += texelFetch(add, int(ab + min(e0 + uint(j), p.block - 1u))).x;
    }
  }
  if (QUADS) {
    y4[yb / 4u] = store_t4(r);
    return;
  }
  for (int j = 0; j < 4; ++j)
    if (e0 + uint(j) < p.block) y[yb + uint(j)] = store_t(r[j]);
}
