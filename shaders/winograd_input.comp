#version 450
// Winograd F(2x2, 3x3) input transform: V = Bᵀ d B for every 4x4 input tile d (stride 2, zero
// padding 1) of a chunk of channels, stored as V[k][c][t] (k = 0..15 the transform position, c
// the channel in the chunk, t the output tile) so that the 16 products U[k]·V[k] are one grouped
// 1x1 convolution. One invocation per (tile, channel).
// A dilated convolution (pad = dilation = d) is a plain 3x3 convolution on each of the d x d
// sub-lattices of the image, so a tile holds outputs d apart: tile row ty covers output rows
// (ty / d) * 2d + ty % d and d below it (likewise for columns).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;

layout(std430, binding = 0) writeonly buffer V { float v[]; };
layout(binding = 1) uniform samplerBuffer x;  // texel reads: branch-free gathers on CPU drivers

layout(push_constant) uniform Params {
  uint off_v, off_x;
  uint H, W;
  uint tiles_w, tiles;
  uint channels;  // in this chunk
  uint dilation;
} p;

int tile_origin(uint t, int d) { return int(t / uint(d)) * 2 * d + int(t % uint(d)); }

void main() {
  const uint t = gl_GlobalInvocationID.x, c = gl_GlobalInvocationID.y;
  if (t >= p.tiles || c >= p.channels) return;
  const int d = int(p.dilation);
  const int y0 = tile_origin(t / p.tiles_w, d) - d, x0 = tile_origin(t % p.tiles_w, d) - d;
  const int H = int(p.H), W = int(p.W);
  const uint plane = p.off_x + c * uint(H * W);
  float tile[4][4];
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      const int yy = y0 + i * d, xx = x0 + j * d;
      const bool inside = yy >= 0 && yy < H && xx >= 0 && xx < W;
      const float loaded = texelFetch(x, int(plane + uint(clamp(yy, 0, H - 1) * W + clamp(xx, 0, W - 1)))).x;
      tile[i][j] = inside ? loaded : 0.0;
    }
  // Rows: Bᵀ tile, with Bᵀ = [1 0 -1 0; 0 1 1 0; 0 -1 1 0; 0 1 0 -1].
  float r[4][4];
  for (int j = 0; j < 4; ++j) {
    r[0][j] = tile[0][j] - tile[2][j];
    r[1][j] = tile[1][j] + tile[2][j];
    r[2][j] = tile[2][j] - tile[1][j];
    r[3][j] = tile[1][j] - tile[3][j];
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
