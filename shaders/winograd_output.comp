#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
#include "activation.glsl"
// Winograd F(MxM, 3x3) output transform (M = 2 or 4): Y = Aᵀ Q A for every tile, from
// Q = M[k][co][t] (the grouped 1x1 products summed over input channels, k over the N x N
// positions, N = M + 2), then + bias, + residual, activation, written into the output view
// (partial tiles at the borders are clipped). One invocation per (tile, output channel).
// Q_QUADS: Q is stored in channel quads, [k*cout/4][t][4] (cout a multiple of 4), as the GEMM
// writes it then (see conv2d.comp's OUTPUT_QUADS).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const uint M = 2;  // output tile size
layout(constant_id = 4) const bool Q_QUADS = false;
// True: each tile row is written as one 4-wide store (and the residual read so): F(4x4,3x3)
// without dilation, with output (and residual) offsets and width multiples of 4. On lavapipe
// every store at per-lane addresses is a loop over the lanes, so this is a quarter of them.
layout(constant_id = 5) const bool ROW_STORES = false;
// Bias and residual where present (specialization constants: see conv2d.comp's HAS_BIAS).
layout(constant_id = 6) const bool HAS_BIAS = false;
layout(constant_id = 7) const bool HAS_RESIDUAL = false;
const uint N = M + 2u;
const uint kMaxN = 6, kMaxM = 4;

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
layout(std430, binding = 0) writeonly buffer Out4 { store_t4 y4[]; };  // ROW_STORES
layout(binding = 1) uniform samplerBuffer m;
layout(std430, binding = 2) readonly buffer Bias { store_t bias[]; };
layout(std430, binding = 3) readonly buffer Residual { store_t res[]; };
layout(std430, binding = 3) readonly buffer Residual4 { store_t4 res4[]; };  // ROW_STORES

layout(push_constant) uniform Params {
  uint off_y, off_m, off_b, off_r;
  uint OH, OW;
  uint tiles_w, tiles;
  uint cout;
  uint act;  // activation: 0 none, 1 ReLU, 2 LeakyReLU
  float slope;
  uint dilation;  // tiles hold outputs `dilation` apart (see winograd_input.comp)
} p;

uint tile_origin(uint t, uint d) { return (t / d) * M * d + t % d; }

// Aᵀ q for one column. F(2x2,3x3): Aᵀ = [1 1 1 0; 0 1 -1 -1].
// F(4x4,3x3): Aᵀ = [1 1 1 1 1 0; 0 1 -1 2 -2 0; 0 1 1 4 4 0; 0 1 -1 8 -8 1].
float[kMaxM] transform(const float q[kMaxN]) {
  float r[kMaxM];
  if (M == 2u) {
    r[0] = q[0] + q[1] + q[2];
    r[1] = q[1] - q[2] - q[3];
    r[2] = 0.0;
    r[3] = 0.0;
  } else {
    const float s1 = q[1] + q[2], d1 = q[1] - q[2], s2 = q[3] + q[4], d2 = q[3] - q[4];
    r[0] = q[0] + s1 + s2;
    r[1] = d1 + 2.0 * d2;
    r[2] = s1 + 4.0 * s2;
    r[3] = d1 + 8.0 * d2 + q[5];
  }
  return r;
}

void main() {
  const uint t = gl_GlobalInvocationID.x, co = gl_GlobalInvocationID.y;
  if (t >= p.tiles || co >= p.cout) return;
  float cols[kMaxN][kMaxM];  // cols[j] = Aᵀ applied to column j of Q
  for (uint j = 0; j < N; ++j) {
    float column[kMaxN];
    for (uint i = 0; i < kMaxN; ++i) column[i] = 0.0;
    for (uint i = 0; i < N; ++i) {
      const uint row = (i * N + j) * p.cout + co;  // of Q: position, output channel
      const uint at = Q_QUADS ? ((row / 4u) * p.tiles + t) * 4u + row % 4u : row * p.tiles + t;
      column[i] = texelFetch(m, int(p.off_m + at)).x;
    }
    cols[j] = transform(column);
  }
  const uint d = p.dilation;
  const uint oy = tile_origin(t / p.tiles_w, d), ox = tile_origin(t % p.tiles_w, d);
  const float b = HAS_BIAS ? float(bias[p.off_b + co]) : 0.0;
  for (uint i = 0; i < M; ++i) {
    float row[kMaxN];
    for (uint j = 0; j < kMaxN; ++j) row[j] = j < N ? cols[j][i] : 0.0;
    const float tile_row[kMaxM] = transform(row);  // (Aᵀ Q A) row i
    if (ROW_STORES) {
      const uint yy = oy + i;
      if (yy >= p.OH) break;
      const uint index = co * p.OH * p.OW + yy * p.OW + ox;  // a multiple of 4
      vec4 v = vec4(tile_row[0], tile_row[1], tile_row[2], tile_row[3]) + b;
      if (HAS_RESIDUAL) v += vec4(res4[(p.off_r + index) / 4u]);
      v = activate(v, p.act, p.slope);
      y4[(p.off_y + index) / 4u] = store_t4(v);
      continue;
    }
    for (uint j = 0; j < M; ++j) {
      const uint yy = oy + i * d, xx = ox + j * d;
      if (yy >= p.OH || xx >= p.OW) continue;
      const uint index = co * p.OH * p.OW + yy * p.OW + xx;
      float v = tile_row[j] + b;
      if (HAS_RESIDUAL) v += float(res[p.off_r + index]);
      v = activate(v, p.act, p.slope);
      y[p.off_y + index] = store_t(v);
    }
  }
}
