#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
// pool: max / average pooling of NCHW views. One invocation per output pixel and block of CB
// channels (grid: pixels along x, channel blocks along y, batch items along z), so the window
// bounds are computed once for the block. Window rules follow
// PyTorch's CPU kernels: max skips padding (implicit -inf) and takes NaN as soon as it sees
// one; avg sums the window in row-major order and divides by the window size clipped to the
// padded input (count_include_pad) or to the input.
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const uint MODE = 0;  // 0 max, 1 avg

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
layout(std430, binding = 1) readonly buffer In { store_t x[]; };

layout(push_constant) uniform Params {
  uint off_y, off_x;
  uint C, CB, H, W, OH, OW;
  uint kernel;    // kh | kw << 16
  uint stride;    // sh | sw << 16
  uint pad;       // ph | pw << 16
  uint dilation;  // dh | dw << 16
  uint bstride_x, bstride_y;
  uint flags;     // bit0: count_include_pad
} p;

void main() {
  const uint pix = gl_GlobalInvocationID.x;
  const uint plane = p.OH * p.OW;
  if (pix >= plane) return;
  const uint n = gl_WorkGroupID.z;
  const uint c0 = gl_WorkGroupID.y * p.CB;
  const uint c1 = min(c0 + p.CB, p.C);
  const int oy = int(pix / p.OW), ox = int(pix % p.OW);
  const int kh = int(p.kernel & 0xffffu), kw = int(p.kernel >> 16);
  const int sh = int(p.stride & 0xffffu), sw = int(p.stride >> 16);
  const int ph = int(p.pad & 0xffffu), pw = int(p.pad >> 16);
  const int H = int(p.H), W = int(p.W);
  const uint HW = p.H * p.W;
  uint xi = p.off_x + n * p.bstride_x + c0 * HW;
  uint yi = p.off_y + n * p.bstride_y + c0 * plane + pix;
  int ih0 = oy * sh - ph, iw0 = ox * sw - pw;
  if (MODE == 0u) {
    const int dh = int(p.dilation & 0xffffu), dw = int(p.dilation >> 16);
    const int ih1 = min(ih0 + (kh - 1) * dh + 1, H), iw1 = min(iw0 + (kw - 1) * dw + 1, W);
    if (ih0 < 0) ih0 += ((-ih0 + dh - 1) / dh) * dh;
    if (iw0 < 0) iw0 += ((-iw0 + dw - 1) / dw) * dw;
    for (uint c = c0; c < c1; ++c, xi += HW, yi += plane) {
      float v = uintBitsToFloat(0xff800000u);  // -inf
      for (int ih = ih0; ih < ih1; ih += dh)
        for (int iw = iw0; iw < iw1; iw += dw) {
          const float t = float(x[xi + uint(ih * W + iw)]);
          if (t > v || isnan(t)) v = t;
        }
      y[yi] = store_t(v);
    }
  } else {
    int ih1 = min(ih0 + kh, H + ph), iw1 = min(iw0 + kw, W + pw);
    const int padded = (ih1 - ih0) * (iw1 - iw0);
    ih0 = max(ih0, 0);
    iw0 = max(iw0, 0);
    ih1 = min(ih1, H);
    iw1 = min(iw1, W);
    const bool empty = ih0 >= ih1 || iw0 >= iw1;
    const float count = float((p.flags & 1u) != 0u ? padded : (ih1 - ih0) * (iw1 - iw0));
    for (uint c = c0; c < c1; ++c, xi += HW, yi += plane) {
      float sum = 0.0;
      for (int ih = ih0; ih < ih1; ++ih)
        for (int iw = iw0; iw < iw1; ++iw) sum += float(x[xi + uint(ih * W + iw)]);
      y[yi] = store_t(empty ? 0.0 : sum / count);
    }
  }
}
