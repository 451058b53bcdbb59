#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
// Standardisation of the pseudo 3-D points (runtime/ops/points_standardize.h; segnet.md §6.6
// step 3): per coordinate the mean over both point sets, then every centred value divided by
// the unbiased standard deviation of all of them. One workgroup; compensated (Kahan) sums, so
// the result does not depend on how the sums are split over invocations.
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };  // [6, n] view: X0n, X1n
layout(std430, binding = 1) readonly buffer In { store_t x[]; };    // [6, n]: X0 rows, then X1 rows

layout(push_constant) uniform Params {
  uint off_y, off_x;
  uint n;
} p;

const uint kThreads = 256u;
shared float partial[kThreads];
shared float mean[3];
shared float std_dev;

struct Kahan { float sum, carry; };
void kahan_add(inout Kahan k, float v) {
  precise float y = v - k.carry;
  precise float t = k.sum + y;
  k.carry = (t - k.sum) - y;
  k.sum = t;
}

// Sum of partial[] (tree order), left in partial[0].
void reduce_partials(uint lid) {
  for (uint s = kThreads / 2u; s > 0u; s >>= 1u) {
    if (lid < s) partial[lid] += partial[lid + s];
    barrier();
  }
}

float centred(uint row, uint i) { return float(x[p.off_x + row * p.n + i]) - mean[row % 3u]; }

void main() {
  const uint lid = gl_LocalInvocationID.x, n = p.n;
  for (uint c = 0u; c < 3u; ++c) {
    Kahan k = Kahan(0.0, 0.0);
    for (uint i = lid; i < n; i += kThreads) {
      kahan_add(k, float(x[p.off_x + c * n + i]));
      kahan_add(k, float(x[p.off_x + (c + 3u) * n + i]));
    }
    partial[lid] = k.sum;
    barrier();
    reduce_partials(lid);
    if (lid == 0u) mean[c] = partial[0] / float(2u * n);
    barrier();
  }
  Kahan k = Kahan(0.0, 0.0);
  for (uint row = 0u; row < 6u; ++row)
    for (uint i = lid; i < n; i += kThreads) {
      const float v = centred(row, i);
      kahan_add(k, v * v);
    }
  partial[lid] = k.sum;
  barrier();
  reduce_partials(lid);
  if (lid == 0u) std_dev = sqrt(partial[0] / float(6u * n - 1u));
  barrier();
  const float s = std_dev;
  for (uint row = 0u; row < 6u; ++row)
    for (uint i = lid; i < n; i += kThreads) y[p.off_y + row * n + i] = store_t(centred(row, i) / s);
}
