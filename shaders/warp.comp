#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
// Backward bilinear warp of features x [N,C,H,W] by a flow field f [N,2,H,W] (channel 0 = u,
// the x displacement; 1 = v), reproducing PyTorch's
//   grid = base + f*s; g = 2*grid/max(size-1,1) - 1;
//   grid_sample(x, g, bilinear, zeros, align_corners=True)
// in float32, including the normalise/un-normalise round trip (ix = (g+1)*((W-1)/2), the form
// PyTorch's CPU kernel uses; it equals ((g+1)/2)*(W-1) exactly). `precise` keeps the compiler
// from contracting those steps into fmas. Weights: w = ix - floor(ix), e = 1 - w, and
// out = ((v_nw*nw + v_ne*ne) + v_sw*sw) + v_se*se with v = 0 for out-of-range corners (the
// product is still taken, so NaN/Inf behave as in PyTorch).
// Validity mask, multiplied into every channel:
//   mode 0 (PWC-Net):   m = the same bilinear sum over an all-ones image; m < 0.9999 -> 0,
//                       then m > 0 -> 1 (NaN stays NaN, as in the reference);
//   mode 1 (rigidmask): m = (|gx| < 1 && |gy| < 1) ? 1 : 0 on the normalised grid.
// Each invocation handles one pixel and a chunk of channels (workgroup y).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;

// True: the output in channel quads, [n][c/4][h][w][4] (C and the chunk multiples of 4), one
// 4-wide store per pixel and quad (on lavapipe each store at per-lane addresses is a loop over
// the lanes); the correlation reads it so (CorrelationOptions::f2_layout).
layout(constant_id = 3) const bool OUT_QUADS = false;

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
layout(std430, binding = 0) writeonly buffer Out4 { store_t4 y4[]; };  // OUT_QUADS
#ifdef DYTANVO_WIDE_STORES
layout(std430, binding = 0) writeonly buffer Out128 { u64vec2 y128[]; };  // OUT_QUADS, see storage.glsl
#endif
// The features come through a texel buffer: on CPU drivers a texel fetch at per-lane addresses
// is one gather, a storage-buffer load a loop over the lanes (the matcher's warps took a quarter
// of the time; see conv2d.comp).
layout(binding = 1) uniform samplerBuffer x;
layout(std430, binding = 2) readonly buffer Flow { store_t f[]; };
layout(std430, binding = 3) writeonly buffer Mask { store_t mask[]; };

layout(push_constant) uniform Params {
  uint off_y, off_x, off_f, off_m;  // element offsets
  uint C, H, W;
  uint chunk;  // channels per invocation
  uint bstride_y, bstride_x, bstride_f, bstride_m;
  uint flags;  // bit0 rigidmask mode, bit1 write the mask
  float scale; // flow multiplier s
} p;

// The four bilinear corners of one output pixel, in the order nw, ne, sw, se: offsets in the
// plane (clamped into it), whether each is inside the map, and their weights.
struct Corners {
  uint offset[4];
  bool inside[4];
  float weight[4];
};

// One channel (from element xi) sampled at the corners, zero where a corner is outside the map.
float sample_channel(uint xi, const Corners k) {
  float v[4];
  // Loaded from the clamped corner, then selected: a NaN or Inf there stays out of the zeros.
  for (uint i = 0; i < 4u; ++i) {
    const float loaded = texelFetch(x, int(xi + k.offset[i])).x;
    v[i] = k.inside[i] ? loaded : 0.0;
  }
  precise float r = v[0] * k.weight[0] + v[1] * k.weight[1];
  r = r + v[2] * k.weight[2];
  r = r + v[3] * k.weight[3];
  return r;
}

void main() {
  const uint plane = p.H * p.W;
  const uint pix = gl_GlobalInvocationID.x;
  if (pix >= plane) return;
  const uint n = gl_WorkGroupID.z;
  const uint row = pix / p.W, col = pix % p.W;

  const uint fi = p.off_f + n * p.bstride_f + pix;
  const float u = float(f[fi]), v = float(f[fi + plane]);
  const float wm1 = float(max(p.W, 2u) - 1u), hm1 = float(max(p.H, 2u) - 1u);  // max(size-1, 1)
  const float wsize = float(p.W) - 1.0, hsize = float(p.H) - 1.0;              // un-normalise
  precise float px = float(col) + u * p.scale;
  precise float py = float(row) + v * p.scale;
  precise float gx = 2.0 * px / wm1 - 1.0;
  precise float gy = 2.0 * py / hm1 - 1.0;
  precise float ix = (gx + 1.0) * (wsize * 0.5);
  precise float iy = (gy + 1.0) * (hsize * 0.5);

  const float x0 = floor(ix), y0 = floor(iy);
  precise float we = ix - x0;  // weight of the east column
  precise float ww = 1.0 - we;
  precise float ws = iy - y0;  // weight of the south row
  precise float wn = 1.0 - ws;
  precise float nw = wn * ww, ne = wn * we, sw = ws * ww, se = ws * we;

  const float W = float(p.W), H = float(p.H);
  const bool vx0 = x0 >= 0.0 && x0 < W, vx1 = x0 + 1.0 >= 0.0 && x0 + 1.0 < W;
  const bool vy0 = y0 >= 0.0 && y0 < H, vy1 = y0 + 1.0 >= 0.0 && y0 + 1.0 < H;
  const bool vnw = vx0 && vy0, vne = vx1 && vy0, vsw = vx0 && vy1, vse = vx1 && vy1;
  // Corner offsets in the plane; clamped so that every load stays in range.
  const int cx0 = int(clamp(x0, 0.0, W - 1.0)), cx1 = int(clamp(x0 + 1.0, 0.0, W - 1.0));
  const int cy0 = int(clamp(y0, 0.0, H - 1.0)), cy1 = int(clamp(y0 + 1.0, 0.0, H - 1.0));
  const uint onw = uint(cy0) * p.W + uint(cx0), one = uint(cy0) * p.W + uint(cx1);
  const uint osw = uint(cy1) * p.W + uint(cx0), ose = uint(cy1) * p.W + uint(cx1);

  precise float m;
  if ((p.flags & 1u) != 0u) {
    m = (abs(gx) < 1.0 && abs(gy) < 1.0) ? 1.0 : 0.0;
  } else {
    precise float s = (vnw ? 1.0 : 0.0) * nw + (vne ? 1.0 : 0.0) * ne;
    s = s + (vsw ? 1.0 : 0.0) * sw;
    s = s + (vse ? 1.0 : 0.0) * se;
    m = s;
    if (m < 0.9999) m = 0.0;
    if (m > 0.0) m = 1.0;
  }

  const Corners k = Corners(uint[4](onw, one, osw, ose), bool[4](vnw, vne, vsw, vse), float[4](nw, ne, sw, se));
  const uint c0 = gl_WorkGroupID.y * p.chunk;
  const uint c1 = min(c0 + p.chunk, p.C);
  if ((p.flags & 2u) != 0u && c0 == 0u) mask[p.off_m + n * p.bstride_m + pix] = store_t(m);
  uint xi = p.off_x + n * p.bstride_x + c0 * plane;
  uint yi = p.off_y + n * p.bstride_y + c0 * plane + pix;
  if (OUT_QUADS) {
    uint y4i = (p.off_y + n * p.bstride_y) / 4u + (c0 / 4u) * plane + pix;
    for (uint c = c0; c < c1; c += 4u, y4i += plane) {
      vec4 q;
      for (uint i = 0; i < 4u; ++i, xi += plane) q[i] = sample_channel(xi, k) * m;
#ifdef DYTANVO_WIDE_STORES
      y128[y4i] = wide2(q);
#else
      y4[y4i] = store_t4(q);
#endif
    }
    return;
  }
  for (uint c = c0; c < c1; ++c, xi += plane, yi += plane)
    y[yi] = store_t(sample_channel(xi, k) * m);
}
