#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
// Winograd F(MxM, 3x3) output transform (M = 2 or 4): Y = Aᵀ Q A for every tile, from
// Q = M[k][co][t] (the grouped 1x1 products summed over input channels, k over the N x N
// positions, N = M + 2), then + bias, + residual, activation, written into the output view
// (partial tiles at the borders are clipped). One invocation per (tile, output channel).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const uint M = 2;  // output tile size
const uint N = M + 2u;
const uint kMaxN = 6, kMaxM = 4;

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
layout(binding = 1) uniform samplerBuffer m;
layout(std430, binding = 2) readonly buffer Bias { store_t bias[]; };
layout(std430, binding = 3) readonly buffer Residual { store_t res[]; };

layout(push_constant) uniform Params {
  uint off_y, off_m, off_b, off_r;
  uint OH, OW;
  uint tiles_w, tiles;
  uint cout;
  uint flags;  // bit0 bias, bit1 residual, bits 2-3 activation (0 none, 1 relu, 2 leaky)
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
  const uint stride = p.cout * p.tiles;
  float cols[kMaxN][kMaxM];  // cols[j] = Aᵀ applied to column j of Q
  for (uint j = 0; j < N; ++j) {
    float column[kMaxN];
    for (uint i = 0; i < kMaxN; ++i) column[i] = 0.0;
    for (uint i = 0; i < N; ++i) column[i] = texelFetch(m, int(p.off_m + (i * N + j) * stride + co * p.tiles + t)).x;
    cols[j] = transform(column);
  }
  const uint d = p.dilation;
  const uint oy = tile_origin(t / p.tiles_w, d), ox = tile_origin(t % p.tiles_w, d);
  const uint act = (p.flags >> 2) & 3u;
  const float b = (p.flags & 1u) != 0u ? float(bias[p.off_b + co]) : 0.0;
  for (uint i = 0; i < M; ++i) {
    float row[kMaxN];
    for (uint j = 0; j < kMaxN; ++j) row[j] = j < N ? cols[j][i] : 0.0;
    const float tile_row[kMaxM] = transform(row);  // (Aᵀ Q A) row i
    for (uint j = 0; j < M; ++j) {
      const uint yy = oy + i * d, xx = ox + j * d;
      if (yy >= p.OH || xx >= p.OW) continue;
      const uint index = co * p.OH * p.OW + yy * p.OW + xx;
      float v = tile_row[j] + b;
      if ((p.flags & 2u) != 0u) v += float(res[p.off_r + index]);
      if (act == 1u) v = v < 0.0 ? 0.0 : v;
      else if (act == 2u) v = v < 0.0 ? v * p.slope : v;
      y[p.off_y + index] = store_t(v);
    }
  }
}
