#version 450
// Winograd F(2x2, 3x3) output transform: Y = Aᵀ M A for every tile, from M[k][co][t] (the
// grouped 1x1 products summed over input channels), then + bias, + residual, activation, written
// into the output view (partial tiles at odd borders are clipped). One invocation per
// (tile, output channel).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;

layout(std430, binding = 0) writeonly buffer Out { float y[]; };
layout(binding = 1) uniform samplerBuffer m;
layout(std430, binding = 2) readonly buffer Bias { float bias[]; };
layout(std430, binding = 3) readonly buffer Residual { float res[]; };

layout(push_constant) uniform Params {
  uint off_y, off_m, off_b, off_r;
  uint OH, OW;
  uint tiles_w, tiles;
  uint cout;
  uint flags;  // bit0 bias, bit1 residual, bits 2-3 activation (0 none, 1 relu, 2 leaky)
  float slope;
  uint dilation;  // tiles hold outputs `dilation` apart (see winograd_input.comp)
} p;

uint tile_origin(uint t, uint d) { return (t / d) * 2u * d + t % d; }

void main() {
  const uint t = gl_GlobalInvocationID.x, co = gl_GlobalInvocationID.y;
  if (t >= p.tiles || co >= p.cout) return;
  const uint stride = p.cout * p.tiles;
  float q[4][4];
  uint at = p.off_m + co * p.tiles + t;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j, at += stride) q[i][j] = texelFetch(m, int(at)).x;
  // Aᵀ = [1 1 1 0; 0 1 -1 -1], applied on both sides.
  float r[2][4];
  for (int j = 0; j < 4; ++j) {
    r[0][j] = q[0][j] + q[1][j] + q[2][j];
    r[1][j] = q[1][j] - q[2][j] - q[3][j];
  }
  const uint d = p.dilation;
  const uint oy = tile_origin(t / p.tiles_w, d), ox = tile_origin(t % p.tiles_w, d);
  const uint act = (p.flags >> 2) & 3u;
  const float b = (p.flags & 1u) != 0u ? bias[p.off_b + co] : 0.0;
  for (uint i = 0; i < 2u; ++i) {
    const float row[2] = {r[i][0] + r[i][1] + r[i][2], r[i][1] - r[i][2] - r[i][3]};
    for (uint j = 0; j < 2u; ++j) {
      const uint yy = oy + i * d, xx = ox + j * d;
      if (yy >= p.OH || xx >= p.OW) continue;
      const uint index = co * p.OH * p.OW + yy * p.OW + xx;
      float v = row[j] + b;
      if ((p.flags & 2u) != 0u) v += res[p.off_r + index];
      if (act == 1u) v = v < 0.0 ? 0.0 : v;
      else if (act == 2u) v = v < 0.0 ? v * p.slope : v;
      y[p.off_y + index] = v;
    }
  }
}
