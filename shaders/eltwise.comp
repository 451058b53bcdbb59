#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
// eltwise: one element per invocation; channel and pixel of a batch item flattened over x and
// y of the grid, batch item along z. The op is a specialization constant (see EltwiseOp in
// runtime/ops/eltwise.h). Operand b is either the output's layout or 1 channel broadcast over
// channels (bcast_c), and either per item or shared by the batch (bstride_b = 0).
// exp and log: exp_log.glsl.
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const uint OP = 0;
// True (copies whose element counts, offsets and batch strides are multiples of 4): four elements
// per invocation, one RGBA fetch and one 4-wide store (two 64-bit words in the _wide variant), so
// a quarter of the per-lane loops; p.total then counts texels.
layout(constant_id = 4) const bool COPY_QUADS = false;

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
layout(std430, binding = 0) writeonly buffer Out4 { store_t4 y4[]; };  // COPY_QUADS
#ifdef DYTANVO_WIDE_STORES
layout(std430, binding = 0) writeonly buffer Out128 { u64vec2 y128[]; };  // COPY_QUADS, see storage.glsl
#endif
// The inputs come through texel buffers: on CPU drivers a texel fetch at per-lane addresses is one
// gather, a storage-buffer load a loop over the lanes (the decoders' feature copies took about half
// the time).
layout(binding = 1) uniform samplerBuffer a;  // R32F, or RGBA with COPY_QUADS
layout(binding = 2) uniform samplerBuffer b;

layout(push_constant) uniform Params {
  uint off_y, off_a, off_b;
  uint total;  // C * H * W of one batch item
  uint plane;  // H * W
  uint bstride_y, bstride_a, bstride_b;
  uint bcast_c;
  float p0, p1;
} p;

#include "exp_log.glsl"

void main() {
  const uint idx = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * gl_WorkGroupSize.x +
                   gl_LocalInvocationID.x;
  if (idx >= p.total) return;
  const uint n = gl_WorkGroupID.z;
  if (COPY_QUADS) {
    const vec4 q = texelFetch(a, int((p.off_a + n * p.bstride_a) / 4u + idx));
    const uint at = (p.off_y + n * p.bstride_y) / 4u + idx;
#ifdef DYTANVO_WIDE_STORES
    y128[at] = wide2(q);
#else
    y4[at] = store_t4(q);
#endif
    return;
  }
  const float v = texelFetch(a, int(p.off_a + n * p.bstride_a + idx)).x;
  float bv = 0.0;
  if (OP == 1u || OP == 2u || OP == 8u)
    bv = texelFetch(b, int(p.off_b + n * p.bstride_b + (p.bcast_c != 0u ? idx % p.plane : idx))).x;
  float r;
  if (OP == 0u) r = v;
  else if (OP == 1u) r = v + bv;
  else if (OP == 2u) r = v * bv;
  else if (OP == 3u) r = p.p0 * v + p.p1;
  else if (OP == 4u) {
    r = v < p.p0 ? p.p0 : v;
    r = r > p.p1 ? p.p1 : r;
  } else if (OP == 5u) r = exp_f32(v);
  else if (OP == 6u) r = log_f32(v);
  else if (OP == 7u) r = 1.0 - v;
  else if (OP == 8u) r = bv > 0.0 ? 0.0 : v;
  else if (OP == 9u) r = v > p.p0 ? 1.0 : 0.0;
  else if (OP == 10u) r = 1.0 / (1.0 + exp_f32(-v));
  else {
    r = p.p0 * v;
    r = r < 0.0 ? r * p.p1 : r;
  }
  y[p.off_y + n * p.bstride_y + idx] = store_t(r);
}
