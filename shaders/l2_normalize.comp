#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
// Channel L2 normalisation (runtime/ops/l2_normalize.h): one invocation per pixel of a batch
// item, two passes over the channels (the squared norm, then the scaled values).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
layout(binding = 1) uniform samplerBuffer x;  // R32F

layout(push_constant) uniform Params {
  uint off_y, off_x;
  uint C, plane;
  uint bstride_y, bstride_x;
  float eps;
} p;

void main() {
  const float eps = p.eps;
  const uint pix = gl_GlobalInvocationID.x;
  if (pix >= p.plane) return;
  const uint n = gl_WorkGroupID.z;
  const uint xb = p.off_x + n * p.bstride_x + pix, yb = p.off_y + n * p.bstride_y + pix;
  float sq = 0.0;
  for (uint c = 0; c < p.C; ++c) {
    const float v = texelFetch(x, int(xb + c * p.plane)).x;
    sq += v * v;
  }
  const float denom = sqrt(sq) + eps;
  for (uint c = 0; c < p.C; ++c) y[yb + c * p.plane] = store_t(texelFetch(x, int(xb + c * p.plane)).x / denom);
}
