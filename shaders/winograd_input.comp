#version 450
#extension GL_GOOGLE_include_directive : require
#ifdef DYTANVO_WIDE_STORES  // the _wide variants (CPU drivers), whose subgroups also claim their work
#extension GL_KHR_shader_subgroup_ballot : require
#define CLAIMED_CONSTANT_ID 8
#define CLAIMED_BINDING 2
#define CLAIMED_SUBGROUPS
#endif
#include "storage.glsl"
#include "position_sets.glsl"
// Winograd F(MxM, 3x3) input transform (M = 2 or 4; M = 6 in the _f6 variant, built with
// DYTANVO_WINOGRAD_F6): V = Bᵀ d B for every NxN input tile d
// (N = M + 2, tiles M apart, zero padding 1) of a chunk of channels, stored as
// V[k/G][c/4][t][k%G][c%4] (k = 0..N²-1 the transform position, in sets of G = INTERLEAVE
// interleaved texel by texel; c the channel in the chunk; t the output tile) so that the N²
// products U[k]·V[k] are one grouped 1x1 convolution reading 4 channels per texel (conv2d's
// channel-quad input with its INTERLEAVE). The chunk is padded to a multiple of 4 channels; the
// padding is written as zeros. One invocation per (tile, channel quad), each position's quad
// written as one 4-wide store: on lavapipe every store at per-lane addresses is a loop over the
// lanes, and the 36 stores per tile and channel were most of this kernel's time. Sets of 4
// positions cut the streams those stores run in from 36 (or 64) to 9 (16), with the same bytes.
// A dilated convolution (pad = dilation = d) is a plain 3x3 convolution on each of the d x d
// sub-lattices of the image, so a tile holds outputs d apart: tile row ty covers output rows
// (ty / d) * M * d + ty % d and the M - 1 rows d, 2d, ... below it (likewise for columns).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const uint M = 2;  // output tile size
// True: x comes in channel quads, [c/4][h][w][4] (its channel count a multiple of 4), as a
// Winograd convolution writes its output then (winograd_output.comp's Y_QUADS): one RGBA fetch
// per tile position instead of 4 gathers.
layout(constant_id = 4) const bool X_QUADS = false;
layout(constant_id = 5) const uint INTERLEAVE = 1;  // G above: 1, 2 or 4, dividing N²
// > 0: a planar x read through an RGBA view, each tile row of a channel as the ROW_TEXELS
// texels that cover it ((N - 1) * ROW_DILATION + 1 elements from any offset in the first texel),
// instead of N one-element gathers: on lavapipe a per-lane R32F fetch is one hardware gather, and a
// per-lane RGBA fetch of four elements cost about 1.3 of them (perf, AMD Zen 3), so F(6x6)'s 8x8
// tile of a channel takes 24 fetches instead of 64 (planar transforms 0.82-0.90x the time, the
// stores now most of it). ROW_DILATION is the layer's dilation (a constant here
// so that each element's place in the row is known when the shader is compiled).
layout(constant_id = 6) const uint ROW_TEXELS = 0;
layout(constant_id = 7) const uint ROW_DILATION = 1;
const uint N = M + 2u;                     // input tile size
#ifdef DYTANVO_WINOGRAD_F6
const uint kMaxN = 8;  // its own variant: 8x8 arrays slowed the smaller tiles' code by 7-15 %
#else
const uint kMaxN = 6;
#endif
const uint kMaxRowTexels = 5;  // (8 - 1) * 2 + 1 elements from any offset: F(6x6) with dilation 2

layout(std430, binding = 0) writeonly buffer V { store_t4 v4[]; };
#ifdef DYTANVO_WIDE_STORES
// The _wide variant (INTERLEAVE even, off_v a multiple of 8): positions k and k + 1 (k even) are
// adjacent texels, stored as one element of four 64-bit words. On lavapipe a store at per-lane
// addresses is a loop over the lanes with a bounds check per scalar it writes, so writing 32 bytes
// as 4 scalars instead of 8 nearly halves the transform's stores.
layout(std430, binding = 0) writeonly buffer V64 { u64vec4 v64[]; };
#endif
layout(binding = 1) uniform samplerBuffer x;  // R32F, or RGBA with X_QUADS or ROW_TEXELS; texel reads: branch-free gathers on CPU drivers

layout(push_constant) uniform Params {
  uint off_v, off_x;  // off_v a multiple of 4
  uint H, W;
  uint tiles_w, tiles;
  uint channels;  // in this chunk
  uint stride;    // channels of V per transform position (a multiple of 4; more than padded for a shared input)
                  // V's offset (off_v) is that of channel 0 of position 0 times INTERLEAVE
  uint dilation;
#ifdef DYTANVO_WIDE_STORES
  uint grid_x, grid_y, grid_z, counter_base, claims;  // claimed_work.glsl's
#endif
} p;
#ifdef DYTANVO_WIDE_STORES
#include "claimed_work.glsl"  // after `p`, which it reads
#endif

// The tile row at image row y (columns x0, x0 + d, ...) of the 4 channel planes starting at
// elements plane[c], zero outside the image (see ROW_TEXELS). The row's first element sits at some offset 0-3 in its first texel, per lane;
// each element is picked by that offset from the 4 candidates. Texel indices are clamped to the
// view: a clamped texel only ever holds elements of columns outside the image, which are zeroed.
void fetch_row(const uint plane[4], const bool real[4], int y, int x0, out vec4 row[kMaxN]) {
  const int H = int(p.H), W = int(p.W), d = int(ROW_DILATION);
  const bool row_inside = y >= 0 && y < H;
  const int last = textureSize(x) - 1;
  for (uint c = 0; c < 4u; ++c) {
    const int first = int(plane[c]) + clamp(y, 0, H - 1) * W + x0;  // may be negative at the top left
    const int texel = first >> 2, shift = first & 3;
    float e[4u * kMaxRowTexels];
    for (uint k = 0; k < ROW_TEXELS; ++k) {
      const vec4 t = texelFetch(x, clamp(texel + int(k), 0, last));
      for (uint u = 0; u < 4u; ++u) e[4u * k + u] = t[u];
    }
    for (uint j = 0; j < N; ++j) {
      const uint at = j * ROW_DILATION;
      const float picked = shift == 0 ? e[at] : shift == 1 ? e[at + 1u] : shift == 2 ? e[at + 2u] : e[at + 3u];
      const int xx = x0 + int(j) * d;
      row[j][c] = row_inside && xx >= 0 && xx < W && real[c] ? picked : 0.0;
    }
  }
}

int tile_origin(uint t, int d) { return int(t / uint(d)) * int(M) * d + int(t % uint(d)); }

// Bᵀ d for one column of the tile, for 4 channels at once. F(2x2,3x3):
// Bᵀ = [1 0 -1 0; 0 1 1 0; 0 -1 1 0; 0 1 0 -1]. F(4x4,3x3) (interpolation points 0, ±1, ±2, ∞):
//   Bᵀ = [4 0 -5 0 1 0; 0 -4 -4 1 1 0; 0 4 -4 -1 1 0; 0 -2 -1 2 1 0; 0 2 -1 -2 1 0; 0 4 0 -5 0 1].
// F(6x6,3x3) (points 0, ±1, ±2, ±1/2, ∞), rows in pairs that share their even and odd parts:
//   Bᵀ = [1 0 -21/4 0 21/4 0 -1 0; 0 1 1 -17/4 -17/4 1 1 0; 0 -1 1 17/4 -17/4 -1 1 0;
//         0 1/2 1/4 -5/2 -5/4 2 1 0; 0 -1/2 1/4 5/2 -5/4 -2 1 0; 0 2 4 -5/2 -5 1/2 1 0;
//         0 -2 4 5/2 -5 -1/2 1 0; 0 -1 0 21/4 0 -21/4 0 1].
vec4[kMaxN] transform(const vec4 d[kMaxN]) {
  vec4 r[kMaxN];
#ifdef DYTANVO_WINOGRAD_F6
  r[0] = d[0] - d[6] + 5.25 * (d[4] - d[2]);
  r[7] = d[7] - d[1] + 5.25 * (d[3] - d[5]);
  vec4 even = d[2] + d[6] - 4.25 * d[4], odd = d[1] + d[5] - 4.25 * d[3];
  r[1] = even + odd;
  r[2] = even - odd;
  even = d[6] + 0.25 * d[2] - 1.25 * d[4];
  odd = 0.5 * d[1] - 2.5 * d[3] + 2.0 * d[5];
  r[3] = even + odd;
  r[4] = even - odd;
  even = d[6] + 4.0 * (d[2] - 1.25 * d[4]);
  odd = 2.0 * d[1] - 2.5 * d[3] + 0.5 * d[5];
  r[5] = even + odd;
  r[6] = even - odd;
#else
  if (M == 2u) {
    r[0] = d[0] - d[2];
    r[1] = d[1] + d[2];
    r[2] = d[2] - d[1];
    r[3] = d[1] - d[3];
    r[4] = vec4(0.0);
    r[5] = vec4(0.0);
  } else {
    r[0] = 4.0 * d[0] - 5.0 * d[2] + d[4];
    r[1] = d[3] + d[4] - 4.0 * (d[1] + d[2]);
    r[2] = d[4] - d[3] + 4.0 * (d[1] - d[2]);
    r[3] = d[4] - d[2] + 2.0 * (d[3] - d[1]);
    r[4] = d[4] - d[2] + 2.0 * (d[1] - d[3]);
    r[5] = 4.0 * d[1] - 5.0 * d[3] + d[5];
  }
#endif
  return r;
}

void run_invocation(const uvec3 invocation) {
  const uint t = invocation.x, q = invocation.y;  // tile, channel quad
  if (t >= p.tiles) return;  // the grid's y covers the padded quads exactly
  const uint quads = p.stride / 4u;  // channel quads of V per position
  const int d = int(p.dilation);
  const int y0 = tile_origin(t / p.tiles_w, d) - d, x0 = tile_origin(t % p.tiles_w, d) - d;
  const int H = int(p.H), W = int(p.W);
  // A padding channel (past the chunk's) reads as zeros, so the GEMM's zero weights meet no
  // NaN; its address is clamped to the last channel.
  bool real[4];
  uint plane[4];
  for (uint i = 0; i < 4u; ++i) {
    const uint c = 4u * q + i;
    real[i] = c < p.channels;
    plane[i] = p.off_x + min(c, p.channels - 1u) * uint(H * W);
  }
  vec4 rows[kMaxN][kMaxN];  // ROW_TEXELS: the tile, rows[i][j]
  for (uint i = 0; ROW_TEXELS > 0u && i < N; ++i) fetch_row(plane, real, y0 + int(i) * d, x0, rows[i]);
  vec4 cols[kMaxN][kMaxN];  // cols[j] = Bᵀ applied to column j of the tile
  for (uint j = 0; j < N; ++j) {
    vec4 column[kMaxN];
    for (uint i = 0; i < kMaxN; ++i) column[i] = vec4(0.0);
    for (uint i = 0; ROW_TEXELS > 0u && i < N; ++i) column[i] = rows[i][j];
    for (uint i = 0; ROW_TEXELS == 0u && i < N; ++i) {
      const int yy = y0 + int(i) * d, xx = x0 + int(j) * d;
      const bool inside = yy >= 0 && yy < H && xx >= 0 && xx < W;
      const uint pixel = uint(clamp(yy, 0, H - 1) * W + clamp(xx, 0, W - 1));
      // Load first, then select: a NaN or Inf at the clamped border pixel stays out of the padding.
      if (X_QUADS) {
        const vec4 loaded = texelFetch(x, int(p.off_x / 4u + q * uint(H * W) + pixel));
        column[i] = inside ? loaded : vec4(0.0);
        continue;
      }
      for (uint c = 0; c < 4u; ++c) {
        const float loaded = texelFetch(x, int(plane[c] + pixel)).x;
        column[i][c] = inside && real[c] ? loaded : 0.0;
      }
    }
    cols[j] = transform(column);
  }
  for (uint i = 0; i < N; ++i) {
    vec4 row[kMaxN];
    for (uint j = 0; j < kMaxN; ++j) row[j] = j < N ? cols[j][i] : vec4(0.0);
    const vec4 r[kMaxN] = transform(row);  // (Bᵀ d B) row i
#ifdef DYTANVO_WIDE_STORES
    for (uint j = 0; j < N; j += 2u)
      v64[(p.off_v / 4u + set_texel(i * N + j, INTERLEAVE, quads, q, p.tiles, t)) / 2u] = wide4(r[j], r[j + 1u]);
#else
    for (uint j = 0; j < N; ++j) v4[p.off_v / 4u + set_texel(i * N + j, INTERLEAVE, quads, q, p.tiles, t)] = store_t4(r[j]);
#endif
  }
}

#ifdef DYTANVO_WIDE_STORES
CLAIMED_MAIN(run_invocation)
#else
void main() { run_invocation(gl_GlobalInvocationID); }
#endif
