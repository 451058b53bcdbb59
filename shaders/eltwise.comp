#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
// eltwise: one element per invocation; channel and pixel of a batch item flattened over x and
// y of the grid, batch item along z. The op is a specialization constant (see EltwiseOp in
// runtime/ops/eltwise.h). Operand b is either the output's layout or 1 channel broadcast over
// channels (bcast_c), and either per item or shared by the batch (bstride_b = 0).
// exp and log are Cephes-style (range reduction with a split ln 2 + minimax polynomial,
// about 1 ulp) with IEEE special cases handled explicitly, so their accuracy and their
// NaN/Inf/zero behaviour do not depend on the driver's built-ins (whose exp/log precision
// Vulkan leaves at 3 + 2|x| ulp and whose results at 0, Inf and NaN it leaves undefined).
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

#define kInf uintBitsToFloat(0x7f800000u)
#define kNaN uintBitsToFloat(0x7fc00000u)

float pow2(int e) { return uintBitsToFloat(uint(e + 127) << 23); }  // e in [-126, 127]

float exp_f32(float x) {
  if (isnan(x)) return x;
  if (x >= 88.72283935546875) return kInf;  // first float above ln(FLT_MAX)
  if (x < -104.0) return 0.0;
  const float k = floor(x * 1.44269504088896341 + 0.5);
  precise float r = x - k * 0.693359375;
  r = r - k * -2.12194440e-4;
  const float z = r * r;
  float q = 1.9875691500e-4;
  q = q * r + 1.3981999507e-3;
  q = q * r + 8.3334519073e-3;
  q = q * r + 4.1665795894e-2;
  q = q * r + 1.6666665459e-1;
  q = q * r + 5.0000001201e-1;
  const float e = q * z + r + 1.0;
  const int n = int(k), n1 = n / 2;
  return e * pow2(n1) * pow2(n - n1);
}

float log_f32(float x) {
  if (isnan(x)) return x;
  if (x < 0.0) return kNaN;
  if (x == 0.0) return -kInf;
  if (isinf(x)) return x;
  int ex;
  float m = frexp(x, ex);  // m in [0.5, 1)
  if (m < 0.707106781186547524) {
    ex -= 1;
    m = m + m - 1.0;
  } else {
    m = m - 1.0;
  }
  const float z = m * m;
  float q = 7.0376836292e-2;
  q = q * m - 1.1514610310e-1;
  q = q * m + 1.1676998740e-1;
  q = q * m - 1.2420140846e-1;
  q = q * m + 1.4249322787e-1;
  q = q * m - 1.6668057665e-1;
  q = q * m + 2.0000714765e-1;
  q = q * m - 2.4999993993e-1;
  q = q * m + 3.3333331174e-1;
  const float fe = float(ex);
  precise float s = q * m * z;
  s = s + fe * -2.12194440e-4;
  s = s - 0.5 * z;
  s = m + s;
  s = s + fe * 0.693359375;
  return s;
}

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
  else r = 1.0 / (1.0 + exp_f32(-v));
  y[p.off_y + n * p.bstride_y + idx] = store_t(r);
}
