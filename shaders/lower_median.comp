#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
// Lower median (runtime/ops/lower_median.h): the element of sorted index (N - 1) / 2, as
// torch.median of a whole tensor. One workgroup; a radix select over the floats' order-preserving
// 32-bit keys, 8 bits per pass from the top: each pass histograms the keys that share the prefix
// found so far, then picks the bucket holding the wanted rank.
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
layout(std430, binding = 1) readonly buffer In { store_t x[]; };

layout(push_constant) uniform Params {
  uint off_y, off_x;
  uint count;
} p;

shared uint histogram[256];
shared uint prefix, rank;

// Negative floats flipped whole, positive ones get the sign bit: unsigned order = float order.
uint order_key(float v) {
  const uint b = floatBitsToUint(v);
  return (b & 0x80000000u) != 0u ? ~b : (b | 0x80000000u);
}
float key_value(uint k) { return uintBitsToFloat((k & 0x80000000u) != 0u ? (k & 0x7fffffffu) : ~k); }

void main() {
  const uint lid = gl_LocalInvocationID.x, threads = gl_WorkGroupSize.x;
  if (lid == 0u) {
    prefix = 0u;
    rank = (p.count - 1u) / 2u;
  }
  for (int shift = 24; shift >= 0; shift -= 8) {
    for (uint b = lid; b < 256u; b += threads) histogram[b] = 0u;
    barrier();
    const uint high_mask = shift == 24 ? 0u : (0xffffffffu << uint(shift + 8));
    const uint want = prefix & high_mask;
    for (uint i = lid; i < p.count; i += threads) {
      const uint k = order_key(float(x[p.off_x + i]));
      if ((k & high_mask) == want) atomicAdd(histogram[(k >> uint(shift)) & 255u], 1u);
    }
    barrier();
    if (lid == 0u) {
      uint below = 0u, digit = 0u;
      for (; digit < 255u && below + histogram[digit] <= rank; ++digit) below += histogram[digit];
      rank -= below;
      prefix = want | (digit << uint(shift));
    }
    barrier();
  }
  if (lid == 0u) y[p.off_y] = store_t(key_value(prefix));
}
