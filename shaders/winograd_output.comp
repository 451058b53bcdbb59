#version 450
#extension GL_GOOGLE_include_directive : require
#ifdef DYTANVO_WIDE_STORES  // the _wide variants (CPU drivers), whose subgroups also claim their work
#extension GL_KHR_shader_subgroup_ballot : require
#define CLAIMED_CONSTANT_ID 11
#define CLAIMED_BINDING 4
#define CLAIMED_SUBGROUPS
#endif
#include "storage.glsl"
#include "activation.glsl"
#include "position_sets.glsl"
// Winograd F(MxM, 3x3) output transform (M = 2 or 4; M = 6 in the _f6 variant, built with
// DYTANVO_WINOGRAD_F6): Y = Aᵀ Q A for every tile, from
// Q = M[k][co][t] (the grouped 1x1 products summed over input channels, k over the N x N
// positions, N = M + 2), then + bias, + residual, activation, written into the output view
// (partial tiles at the borders are clipped).
// Q_QUADS: Q is stored in channel quads, [k*cout/4][t][4] (cout a multiple of 4), as the GEMM
// writes it then (see conv2d.comp's OUTPUT_QUADS); one invocation per (tile, quad of output
// channels) reads each position as one RGBA texel. Otherwise one per (tile, output channel).
// Quads come with the positions in sets of G = INTERLEAVE interleaved texel by texel,
// [k/G][co/4][t][k%G][4], as the GEMM writes them when it reads V so (see winograd_input.comp).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const uint M = 2;  // output tile size
layout(constant_id = 4) const bool Q_QUADS = false;
// True: each tile row is written as one 4-wide store (and the residual read so): F(4x4,3x3)
// without dilation, with output (and residual) offsets and width multiples of 4. On lavapipe
// every store at per-lane addresses is a loop over the lanes, so this is a quarter of them.
// F(6x6,3x3) rows go as 3 pairs of 2-wide stores (offsets and width even): half of them.
layout(constant_id = 5) const bool ROW_STORES = false;
// Bias and residual where present (specialization constants: see conv2d.comp's HAS_BIAS).
layout(constant_id = 6) const bool HAS_BIAS = false;
layout(constant_id = 7) const bool HAS_RESIDUAL = false;
// True (with Q_QUADS): the output and residual in channel quads, [c/4][h][w][4], one RGBA store
// per output pixel for the invocation's 4 channels instead of 4 single stores (dilated tiles,
// whose rows are not adjacent pixels, have no ROW_STORES); for a next Winograd convolution's
// input transform (X_QUADS).
layout(constant_id = 8) const bool Y_QUADS = false;
layout(constant_id = 9) const uint INTERLEAVE = 1;  // with Q_QUADS: 1, 2 or 4, dividing N²
// The activation (0 none, 1 ReLU, 2 LeakyReLU), a specialization constant (see conv2d.comp's ACT).
layout(constant_id = 10) const uint ACT = 0;
const uint N = M + 2u;
#ifdef DYTANVO_WINOGRAD_F6
const uint kMaxN = 8, kMaxM = 6;  // see winograd_input.comp
#else
const uint kMaxN = 6, kMaxM = 4;
#endif
const uint C = Q_QUADS ? 4u : 1u;  // output channels per invocation

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
layout(std430, binding = 0) writeonly buffer Out4 { store_t4 y4[]; };  // ROW_STORES (M = 4), Y_QUADS
layout(std430, binding = 0) writeonly buffer Out2 { store_t2 y2[]; };  // ROW_STORES (M = 6)
#ifdef DYTANVO_WIDE_STORES  // the same stores with half as many scalars (see storage.glsl)
layout(std430, binding = 0) writeonly buffer Out64 { uint64_t y64[]; };
layout(std430, binding = 0) writeonly buffer Out128 { u64vec2 y128[]; };
#endif
layout(binding = 1) uniform samplerBuffer m;  // RGBA texels with Q_QUADS, else R32F
layout(std430, binding = 2) readonly buffer Bias { store_t bias[]; };
layout(std430, binding = 3) readonly buffer Residual { store_t res[]; };
layout(std430, binding = 3) readonly buffer Residual4 { store_t4 res4[]; };  // ROW_STORES (M = 4), Y_QUADS
layout(std430, binding = 3) readonly buffer Residual2 { store_t2 res2[]; };  // ROW_STORES (M = 6)

layout(push_constant) uniform Params {
  uint off_y, off_m, off_b, off_r;
  uint OH, OW;
  uint tiles_w, tiles;
  uint cout;
  float slope;  // LeakyReLU's (ACT = 2)
  uint dilation;  // tiles hold outputs `dilation` apart (see winograd_input.comp)
#ifdef DYTANVO_WIDE_STORES
  uint grid_x, grid_y, grid_z, counter_base, claims;  // claimed_work.glsl's
#endif
} p;
#ifdef DYTANVO_WIDE_STORES
#include "claimed_work.glsl"  // after `p`, which it reads
#endif

uint tile_origin(uint t, uint d) { return (t / d) * M * d + t % d; }

// Aᵀ q for one column, for up to 4 output channels at once. F(2x2,3x3): Aᵀ = [1 1 1 0; 0 1 -1 -1].
// F(4x4,3x3): Aᵀ = [1 1 1 1 1 0; 0 1 -1 2 -2 0; 0 1 1 4 4 0; 0 1 -1 8 -8 1].
// F(6x6,3x3): Aᵀ = [1 1 1 1 1 1 1 0; 0 1 -1 2 -2 1/2 -1/2 0; 0 1 1 4 4 1/4 1/4 0;
//   0 1 -1 8 -8 1/8 -1/8 0; 0 1 1 16 16 1/16 1/16 0; 0 1 -1 32 -32 1/32 -1/32 1].
vec4[kMaxM] transform(const vec4 q[kMaxN]) {
  vec4 r[kMaxM];
#ifdef DYTANVO_WINOGRAD_F6
  const vec4 s1 = q[1] + q[2], d1 = q[1] - q[2], s2 = q[3] + q[4], d2 = q[3] - q[4];
  const vec4 s3 = q[5] + q[6], d3 = q[5] - q[6];
  r[0] = q[0] + s1 + s2 + s3;
  r[1] = d1 + 2.0 * d2 + 0.5 * d3;
  r[2] = s1 + 4.0 * s2 + 0.25 * s3;
  r[3] = d1 + 8.0 * d2 + 0.125 * d3;
  r[4] = s1 + 16.0 * s2 + 0.0625 * s3;
  r[5] = d1 + 32.0 * d2 + 0.03125 * d3 + q[7];
#else
  if (M == 2u) {
    r[0] = q[0] + q[1] + q[2];
    r[1] = q[1] - q[2] - q[3];
    r[2] = vec4(0.0);
    r[3] = vec4(0.0);
  } else {
    const vec4 s1 = q[1] + q[2], d1 = q[1] - q[2], s2 = q[3] + q[4], d2 = q[3] - q[4];
    r[0] = q[0] + s1 + s2;
    r[1] = d1 + 2.0 * d2;
    r[2] = s1 + 4.0 * s2;
    r[3] = d1 + 8.0 * d2 + q[5];
  }
#endif
  return r;
}

void run_invocation(const uvec3 invocation) {
  const uint t = invocation.x, co0 = invocation.y * C;
  // The bias before the first branch: the same address in every lane, loaded once for all of
  // them (inside a branch lavapipe loads it lane by lane).
  float b[4];
  for (uint c = 0; c < C; ++c) b[c] = HAS_BIAS ? float(bias[p.off_b + min(co0 + c, p.cout - 1u)]) : 0.0;
  // Read before the first store (see conv2d.comp's cout_g).
  const float slope = p.slope;
  const uint OH = p.OH, OW = p.OW, off_y = p.off_y, off_r = p.off_r;
  if (t >= p.tiles || co0 >= p.cout) return;
  vec4 cols[kMaxN][kMaxM];  // cols[j] = Aᵀ applied to column j of Q
  for (uint j = 0; j < N; ++j) {
    vec4 column[kMaxN];
    for (uint i = 0; i < kMaxN; ++i) column[i] = vec4(0.0);
    for (uint i = 0; i < N; ++i) {
      const uint k = i * N + j;  // position
      const uint quad = p.off_m / 4u + set_texel(k, INTERLEAVE, p.cout / 4u, co0 / 4u, p.tiles, t);
      column[i] = Q_QUADS ? texelFetch(m, int(quad)) : vec4(texelFetch(m, int(p.off_m + (k * p.cout + co0) * p.tiles + t)).x);
    }
    cols[j] = transform(column);
  }
  const uint d = p.dilation;
  const uint oy = tile_origin(t / p.tiles_w, d), ox = tile_origin(t % p.tiles_w, d);
  for (uint i = 0; i < M; ++i) {
    vec4 row[kMaxN];
    for (uint j = 0; j < kMaxN; ++j) row[j] = j < N ? cols[j][i] : vec4(0.0);
    const vec4 tile_row[kMaxM] = transform(row);  // (Aᵀ Q A) row i, one component per channel
    if (Y_QUADS) {
      for (uint j = 0; j < M; ++j) {
        const uint yy = oy + i * d, xx = ox + j * d;
        if (yy >= OH || xx >= OW) continue;
        const uint texel = (co0 / 4u) * OH * OW + yy * OW + xx;
        vec4 v = tile_row[j] + vec4(b[0], b[1], b[2], b[3]);
        if (HAS_RESIDUAL) v += vec4(res4[off_r / 4u + texel]);
        v = activate(v, ACT, slope);
#ifdef DYTANVO_WIDE_STORES
        y128[off_y / 4u + texel] = wide2(v);
#else
        y4[off_y / 4u + texel] = store_t4(v);
#endif
      }
      continue;
    }
    for (uint c = 0; c < C; ++c) {
      const uint plane = (co0 + c) * OH * OW;
      if (ROW_STORES) {
        const uint yy = oy + i;
        if (yy >= OH) break;
        const uint index = plane + yy * OW + ox;  // a multiple of 4 (M = 4) or of 2 (M = 6)
#ifdef DYTANVO_WINOGRAD_F6
        if (M == 6u) {  // the row as 3 pairs, each one 2-wide store
          for (uint j = 0; j < M; j += 2u) {
            if (ox + j >= OW) continue;  // OW is even: both of a pair or neither
            vec2 v = vec2(tile_row[j][c], tile_row[j + 1u][c]) + b[c];
            if (HAS_RESIDUAL) v += vec2(res2[(off_r + index + j) / 2u]);
            v = activate(vec4(v, 0.0, 0.0), ACT, slope).xy;
#ifdef DYTANVO_WIDE_STORES
            y64[(off_y + index + j) / 2u] = wide(v.x, v.y);
#else
            y2[(off_y + index + j) / 2u] = store_t2(v);
#endif
          }
          continue;
        }
#endif
        vec4 v = vec4(tile_row[0][c], tile_row[1][c], tile_row[2][c], tile_row[3][c]) + b[c];
        if (HAS_RESIDUAL) v += vec4(res4[(off_r + index) / 4u]);
        v = activate(v, ACT, slope);
#ifdef DYTANVO_WIDE_STORES
        y128[(off_y + index) / 4u] = wide2(v);
#else
        y4[(off_y + index) / 4u] = store_t4(v);
#endif
        continue;
      }
      for (uint j = 0; j < M; ++j) {
        const uint yy = oy + i * d, xx = ox + j * d;
        if (yy >= OH || xx >= OW) continue;
        const uint index = plane + yy * OW + xx;
        float v = tile_row[j][c] + b[c];
        if (HAS_RESIDUAL) v += float(res[off_r + index]);
        v = activate(v, ACT, slope);
        y[off_y + index] = store_t(v);
      }
    }
  }
}

#ifdef DYTANVO_WIDE_STORES
CLAIMED_MAIN(run_invocation)
#else
void main() { run_invocation(gl_GlobalInvocationID); }
#endif
