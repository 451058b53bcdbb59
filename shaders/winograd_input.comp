#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
// Winograd F(MxM, 3x3) input transform (M = 2 or 4): V = Bᵀ d B for every NxN input tile d
// (N = M + 2, tiles M apart, zero padding 1) of a chunk of channels, stored as V[k][c/4][t][c%4]
// (k = 0..N²-1 the transform position, c the channel in the chunk, t the output tile) so that the
// N² products U[k]·V[k] are one grouped 1x1 convolution reading 4 channels per texel (conv2d's
// channel-quad input). The chunk is padded to a multiple of 4 channels; the padding is written
// as zeros. One invocation per (tile, channel).
// A dilated convolution (pad = dilation = d) is a plain 3x3 convolution on each of the d x d
// sub-lattices of the image, so a tile holds outputs d apart: tile row ty covers output rows
// (ty / d) * M * d + ty % d and the M - 1 rows d, 2d, ... below it (likewise for columns).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const uint M = 2;  // output tile size
const uint N = M + 2u;                     // input tile size
const uint kMaxN = 6;

layout(std430, binding = 0) writeonly buffer V { store_t v[]; };
layout(binding = 1) uniform samplerBuffer x;  // texel reads: branch-free gathers on CPU drivers

layout(push_constant) uniform Params {
  uint off_v, off_x;
  uint H, W;
  uint tiles_w, tiles;
  uint channels;  // in this chunk
  uint padded;    // channels rounded up to a multiple of 4
  uint stride;    // channels of V per transform position (at least padded; more for a shared input)
  uint dilation;
} p;

int tile_origin(uint t, int d) { return int(t / uint(d)) * int(M) * d + int(t % uint(d)); }

// Bᵀ d for one column of the tile. F(2x2,3x3): Bᵀ = [1 0 -1 0; 0 1 1 0; 0 -1 1 0; 0 1 0 -1].
// F(4x4,3x3) (interpolation points 0, ±1, ±2, ∞):
//   Bᵀ = [4 0 -5 0 1 0; 0 -4 -4 1 1 0; 0 4 -4 -1 1 0; 0 -2 -1 2 1 0; 0 2 -1 -2 1 0; 0 4 0 -5 0 1].
float[kMaxN] transform(const float d[kMaxN]) {
  float r[kMaxN];
  if (M == 2u) {
    r[0] = d[0] - d[2];
    r[1] = d[1] + d[2];
    r[2] = d[2] - d[1];
    r[3] = d[1] - d[3];
    r[4] = 0.0;
    r[5] = 0.0;
  } else {
    r[0] = 4.0 * d[0] - 5.0 * d[2] + d[4];
    r[1] = d[3] + d[4] - 4.0 * (d[1] + d[2]);
    r[2] = d[4] - d[3] + 4.0 * (d[1] - d[2]);
    r[3] = d[4] - d[2] + 2.0 * (d[3] - d[1]);
    r[4] = d[4] - d[2] + 2.0 * (d[1] - d[3]);
    r[5] = 4.0 * d[1] - 5.0 * d[3] + d[5];
  }
  return r;
}

void main() {
  const uint t = gl_GlobalInvocationID.x, c = gl_GlobalInvocationID.y;
  if (t >= p.tiles || c >= p.padded) return;
  const uint stride = p.stride * p.tiles;  // between transform positions
  uint at = p.off_v + ((c / 4u) * p.tiles + t) * 4u + c % 4u;
  // A padding channel transforms an all-zero tile, so the GEMM's zero weights meet no NaN. Not a
  // separate branch that stores zeros: lavapipe runs every branch under a lane mask, so its 36
  // store loops over the lanes would run for every invocation.
  const bool real_channel = c < p.channels;
  const int d = int(p.dilation);
  const int y0 = tile_origin(t / p.tiles_w, d) - d, x0 = tile_origin(t % p.tiles_w, d) - d;
  const int H = int(p.H), W = int(p.W);
  const uint plane = p.off_x + min(c, p.channels - 1u) * uint(H * W);
  float cols[kMaxN][kMaxN];  // cols[j] = Bᵀ applied to column j of the tile
  for (uint j = 0; j < N; ++j) {
    float column[kMaxN];
    for (uint i = 0; i < kMaxN; ++i) column[i] = 0.0;
    for (uint i = 0; i < N; ++i) {
      const int yy = y0 + int(i) * d, xx = x0 + int(j) * d;
      const bool inside = real_channel && yy >= 0 && yy < H && xx >= 0 && xx < W;
      const float loaded = texelFetch(x, int(plane + uint(clamp(yy, 0, H - 1) * W + clamp(xx, 0, W - 1)))).x;
      column[i] = inside ? loaded : 0.0;
    }
    cols[j] = transform(column);
  }
  for (uint i = 0; i < N; ++i) {
    float row[kMaxN];
    for (uint j = 0; j < kMaxN; ++j) row[j] = j < N ? cols[j][i] : 0.0;
    const float r[kMaxN] = transform(row);  // (Bᵀ d B) row i
    for (uint j = 0; j < N; ++j, at += stride) v[at] = store_t(r[j]);
  }
}
