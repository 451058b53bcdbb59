#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
// PyTorch's PixelShuffle(r): out[n][c][y][x] = in[n][c r² + (y % r) r + x % r][y / r][x / r].
// One output pixel of one channel per invocation: x over the output plane, y over the channels,
// z over the batch. Input reads are texel fetches (on CPU drivers a gather, not a loop over the
// lanes as a storage-buffer load is).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
layout(binding = 1) uniform samplerBuffer x;

layout(push_constant) uniform Params {
  uint off_y, off_x;
  uint H, W;  // input plane
  uint r;
  uint bstride_y, bstride_x;
} p;

void main() {
  const uint OW = p.W * p.r, OH = p.H * p.r;
  const uint pix = gl_GlobalInvocationID.x, c = gl_GlobalInvocationID.y, n = gl_GlobalInvocationID.z;
  if (pix >= OH * OW) return;
  const uint oy = pix / OW, ox = pix % OW;
  const uint ci = (c * p.r + oy % p.r) * p.r + ox % p.r;
  const float v = texelFetch(x, int(p.off_x + n * p.bstride_x + (ci * p.H + oy / p.r) * p.W + ox / p.r)).x;
  y[p.off_y + n * p.bstride_y + c * OH * OW + pix] = store_t(v);
}
