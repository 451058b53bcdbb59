#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
// softmax over channels: one invocation per (group g, pixel) of a batch item, three passes
// over the K channels k * G + g: the maximum (NaN propagates, as PyTorch's vectorised max
// does), e = exp(x - max) stored to the output with their sum, then e / sum. Inputs with
// +Inf, or only -Inf, give NaN like PyTorch (Inf - Inf). exp is the same Cephes-style
// exp as eltwise.comp (about 1 ulp, IEEE special cases handled explicitly).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;

layout(std430, binding = 0) buffer Out { store_t y[]; };
layout(std430, binding = 1) readonly buffer In { store_t x[]; };

layout(push_constant) uniform Params {
  uint off_y, off_x;
  uint K, G, plane;
  uint bstride_x, bstride_y;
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

void main() {
  const uint idx = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * gl_WorkGroupSize.x +
                   gl_LocalInvocationID.x;
  if (idx >= p.G * p.plane) return;
  const uint n = gl_WorkGroupID.z;
  const uint g = idx / p.plane;
  const uint pix = idx - g * p.plane;
  const uint step = p.G * p.plane;
  const uint xb = p.off_x + n * p.bstride_x + g * p.plane + pix;
  const uint yb = p.off_y + n * p.bstride_y + g * p.plane + pix;
  float m = -kInf;
  for (uint k = 0; k < p.K; ++k) {
    const float v = float(x[xb + k * step]);
    if (v > m || isnan(v)) m = v;
  }
  float sum = 0.0;
  for (uint k = 0; k < p.K; ++k) {
    const float e = exp_f32(float(x[xb + k * step]) - m);
    y[yb + k * step] = store_t(e);
    sum += e;
  }
  for (uint k = 0; k < p.K; ++k) y[yb + k * step] = store_t(float(y[yb + k * step]) / sum);
}
