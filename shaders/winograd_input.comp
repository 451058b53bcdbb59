#version 450
// Winograd F(2x2, 3x3) input transform: V = Bᵀ d B for every 4x4 input tile d (stride 2, zero
// padding 1) of a chunk of channels, stored as V[k][c][t] (k = 0..15 the transform position, c
// the channel in the chunk, t the output tile) so that the 16 products U[k]·V[k] are one grouped
// 1x1 convolution. One invocation per (tile, channel).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;

layout(std430, binding = 0) writeonly buffer V { float v[]; };
layout(binding = 1) uniform samplerBuffer x;  // texel reads: branch-free gathers on CPU drivers

layout(push_constant) uniform Params {
  uint off_v, off_x;
  uint H, W;
  uint tiles_w, tiles;
  uint channels;  // in this chunk
} p;

void main() {
  const uint t = gl_GlobalInvocationID.x, c = gl_GlobalInvocationID.y;
  if (t >= p.tiles || c >= p.channels) return;
  const int y0 = int(t / p.tiles_w) * 2 - 1, x0 = int(t % p.tiles_w) * 2 - 1;
  const int H = int(p.H), W = int(p.W);
  const uint plane = p.off_x + c * uint(H * W);
  float d[4][4];
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      const int yy = y0 + i, xx = x0 + j;
      const bool inside = yy >= 0 && yy < H && xx >= 0 && xx < W;
      const float loaded = texelFetch(x, int(plane + uint(clamp(yy, 0, H - 1) * W + clamp(xx, 0, W - 1)))).x;
      d[i][j] = inside ? loaded : 0.0;
    }
  // Rows: Bᵀ d, with Bᵀ = [1 0 -1 0; 0 1 1 0; 0 -1 1 0; 0 1 0 -1].
  float r[4][4];
  for (int j = 0; j < 4; ++j) {
    r[0][j] = d[0][j] - d[2][j];
    r[1][j] = d[1][j] + d[2][j];
    r[2][j] = d[2][j] - d[1][j];
    r[3][j] = d[1][j] - d[3][j];
  }
  const uint stride = p.channels * p.tiles;  // between transform positions
  uint at = p.off_v + c * p.tiles + t;
  for (int i = 0; i < 4; ++i) {
    v[at] = r[i][0] - r[i][2];
    v[at + stride] = r[i][1] + r[i][2];
    v[at + 2u * stride] = r[i][2] - r[i][1];
    v[at + 3u * stride] = r[i][1] - r[i][3];
    at += 4u * stride;
  }
}
