#version 450
#extension GL_GOOGLE_include_directive : require
#include "storage.glsl"
#include "activation.glsl"
// Transposed convolution (PyTorch ConvTranspose2d, dilation 1, groups 1) as a gather: each
// invocation computes OB output channels of TX output pixels of one phase row, summing only the
// taps that land on them. The dispatch's z axis runs over (batch, phase), phase = (Y mod sh,
// X mod sw): inside a phase every pixel uses the same kernel taps (ky = ky0, ky0 + sh, ...), so
// the weights depend only on the workgroup. The TX pixels of an invocation are adjacent in the
// phase grid, so their taps of one kernel row read one window of TX + NTX - 1 input values and
// share each weight load. The weights, the same for every lane, come as RGBA32F texels: on
// lavapipe a storage-buffer load in a loop runs lane by lane with a bounds check each, while a
// texel fetch is four plain loads and a transpose (see conv2d.comp); 1-, 2- and 4-channel blocks
// take one texel per tap and input channel. Epilogue: + bias, then activation (none / ReLU /
// LeakyReLU).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const uint OB = 8;   // output channels per invocation (1, 2, 4, 8)
layout(constant_id = 4) const int TX = 4;    // phase pixels per invocation along x
layout(constant_id = 5) const int NTX = 2;   // ceil(kw / sw): taps per kernel row in a phase
layout(constant_id = 6) const bool HAS_BIAS = false;  // see conv2d.comp's HAS_BIAS
// The activation (0 none, 1 ReLU, 2 LeakyReLU), a specialization constant (see conv2d.comp's ACT).
layout(constant_id = 7) const uint ACT = 0;
const int WIN = TX + NTX - 1;
const uint SLOTS = OB > 4u ? OB : 4u;  // weights per tap and input channel, whole texels

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
// Per-lane reads through texel buffers: branch-free gathers on CPU drivers (see conv2d.comp).
layout(binding = 1) uniform samplerBuffer x;
layout(binding = 2) uniform samplerBuffer w4;  // RGBA texels: [block][ky][kx][ci][SLOTS]
layout(std430, binding = 3) readonly buffer Bias { store_t bias[]; };

layout(push_constant) uniform Params {
  uint off_y, off_x, off_w, off_b;  // element offsets (off_w a multiple of 4)
  uint cin, H, W;
  uint cout, OH, OW;
  uint kh, kw;
  uint stride;  // sh | sw << 16
  uint pad;     // ph | pw << 16
  uint bstride_x, bstride_y;
  float slope;  // LeakyReLU's (ACT = 2)
} p;

void main() {
  const uint sh = p.stride & 0xffffu, sw = p.stride >> 16;
  const uint ph = p.pad & 0xffffu, pw = p.pad >> 16;
  const uint phases = sh * sw;
  const uint n = gl_WorkGroupID.z / phases;
  const uint phase = gl_WorkGroupID.z % phases;
  const uint py = phase / sw, px = phase % sw;
  if (py >= p.OH || px >= p.OW) return;
  const uint OHp = (p.OH - py + sh - 1u) / sh, OWp = (p.OW - px + sw - 1u) / sw;
  const uint tiles = (OWp + uint(TX) - 1u) / uint(TX);
  const uint t = gl_GlobalInvocationID.x;
  if (t >= OHp * tiles) return;
  const uint qy = t / tiles;
  const int qx0 = int(t % tiles) * TX;

  // Taps ky = ky0 + a*sh read input row iy0 - a; taps kx = kx0 + b*sw of pixel j read input
  // column ix0 + j - b = window[j + NTX-1 - b], the window starting at ix0 - (NTX-1).
  const uint ky0 = (py + ph) % sh, kx0 = (px + pw) % sw;
  const int iy0 = int(qy + (py + ph) / sh);
  const int xw0 = qx0 + int((px + pw) / sw) - (NTX - 1);
  const int H = int(p.H), W = int(p.W);
  const uint plane = p.H * p.W;
  const uint block = gl_WorkGroupID.y;
  const uint xb = p.off_x + n * p.bstride_x;

  // Window columns: clamped addresses, out-of-range values masked to +0.0 (no branch).
  uint wcol[WIN], keep[WIN];
  for (int m = 0; m < WIN; ++m) {
    const int ix = xw0 + m;
    keep[m] = (ix >= 0 && ix < W) ? 0xffffffffu : 0u;
    wcol[m] = uint(clamp(ix, 0, W - 1));
  }

  float acc[TX * OB];
  for (int i = 0; i < TX * int(OB); ++i) acc[i] = 0.0;

  int iy = iy0;
  for (uint ky = ky0; ky < p.kh; ky += sh, --iy) {
    if (iy < 0 || iy >= H) continue;
    uint xr = xb + uint(iy * W);
    const uint wrow = p.off_w / 4u + (block * p.kh + ky) * p.kw * p.cin * (SLOTS / 4u);  // in texels
    for (uint ci = 0; ci < p.cin; ++ci, xr += plane) {
      float win[WIN];
      for (int m = 0; m < WIN; ++m) win[m] = uintBitsToFloat(floatBitsToUint(texelFetch(x, int(xr + wcol[m])).x) & keep[m]);
      for (int b = 0; b < NTX; ++b) {
        const uint kx = kx0 + uint(b) * sw;
        if (kx >= p.kw) break;
        const uint wi = wrow + (kx * p.cin + ci) * (SLOTS / 4u);
        for (uint q = 0; q < SLOTS / 4u; ++q) {
          const vec4 wv = texelFetch(w4, int(wi + q));
          for (uint o = q * 4u; o < min(OB, q * 4u + 4u); ++o)
            for (int j = 0; j < TX; ++j)
              acc[j * int(OB) + int(o)] = fma(win[j + NTX - 1 - b], wv[o - q * 4u], acc[j * int(OB) + int(o)]);
        }
      }
    }
  }

  // The push constants the stores need, read before the first: one read after a store is read
  // again, lane by lane, on lavapipe (see conv2d.comp).
  const uint out_plane = p.OH * p.OW, row0 = p.off_y + n * p.bstride_y + (py + sh * qy) * p.OW + px;
  const uint cout = p.cout, off_b = p.off_b;
  const float slope = p.slope;
  for (int j = 0; j < TX; ++j) {
    const uint qx = uint(qx0 + j);
    if (qx >= OWp) break;
    const uint yb = row0 + sw * qx;
    for (uint o = 0; o < OB; ++o) {
      const uint oc = block * OB + o;
      if (oc >= cout) break;
      float v = acc[j * int(OB) + int(o)];
      if (HAS_BIAS) v += float(bias[off_b + oc]);
      v = activate(v, ACT, slope);
      y[yb + oc * out_plane] = store_t(v);
    }
  }
}
