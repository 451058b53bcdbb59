#version 450
#extension GL_GOOGLE_include_directive : require
#ifdef DYTANVO_SUBGROUP_SHUFFLE  // the conv2d_shuffle variant (CPU drivers), which also claims its workgroups
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_KHR_shader_subgroup_ballot : require
#endif
#include "storage.glsl"
#include "activation.glsl"
#include "position_sets.glsl"
// Direct convolution as an implicit GEMM, register-blocked: each invocation computes OB blocks of
// 8 output channels (blocks of the packed weights) for PIX output pixels. Output pixels run across
// lanes, so the only per-lane loads are input pixels; the weights an invocation reads depend only
// on the workgroup and loop counters, so every lane reads the same texel, and each input load
// feeds 8 * OB FMAs.
// Loop order: taps outside, input channels inside (kUnroll at a time), so each pixel's address
// and padding test are computed once per tap.
// What lavapipe (Mesa 22.3) rewards, measured with perf on its JIT code:
//  - a variable carried around a loop lives in memory and is written back through a masked
//    blend every iteration, so the accumulators are updated once per kUnroll channels;
//  - a storage-buffer load inside a loop is a branchy loop over the lanes even at a uniform
//    address, while an RGBA32F texel fetch is four plain loads and a transpose, so the weights
//    come as RGBA32F texels;
//  - a per-lane R32F texel fetch is one hardware gather, the cheapest per-lane read there is;
//  - a texel fetch costs the same whether the lanes read one texel or eight, and a
//    subgroupShuffle from a constant lane is a register broadcast: so the conv2d_shuffle variant
//    (subgroups of at least 8 lanes) has each lane fetch a different weight texel of the step and
//    shuffles each to every lane, 2 fetches instead of 16 per block and step (the matcher took
//    0.89-0.93x the time, the pose network 0.79-0.80x).
// Epilogue: + bias, + residual (each where present), then activation (none / ReLU / LeakyReLU).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const uint PIX = 4;
// False when no tap can fall outside the input (no padding: the Winograd GEMMs and the 1x1
// layers), which drops the clamps and the zero select from the inner loop.
layout(constant_id = 4) const bool PADDED = true;
// True: the input's channels come in interleaved quads, [n][c/4][h][w][4], read as one RGBA
// texel per pixel and 4 channels: 2 texel fetches per pixel and 8 channels instead of 8 R32F
// gathers (a quarter of the loads). Only for unpadded inputs with cin_g a multiple of 4 (the
// Winograd GEMMs, whose input transform writes that layout).
layout(constant_id = 5) const bool INPUT_QUADS = false;
// Blocks of 8 output channels per invocation (1 to 4): each input load feeds 8 * OB outputs.
layout(constant_id = 6) const uint OB = 1;
// True: output and residual in channel quads, [n][c/4][h][w][4] (cout_g a multiple of 4), written
// as one 4-channel store per pixel: on lavapipe every store at per-lane addresses is a loop over
// the lanes, so one loop stores 4 values instead of 1 (the Winograd GEMMs' products).
layout(constant_id = 7) const bool OUTPUT_QUADS = false;
// The optional epilogue inputs are specialization constants, not push-constant flags: lavapipe
// runs both sides of every branch under a lane mask, so a skipped `if (flag) v += bias[i]` would
// still run its loop over the lanes for each load (the matcher took 0.94-0.95x the time without).
layout(constant_id = 8) const bool HAS_BIAS = false;
layout(constant_id = 9) const bool HAS_RESIDUAL = false;
// True when a group has at most 4 output channels (the 2-output flow predictors): only the low
// half of each block of 8 is multiplied (the high half's weights and products are dead code).
layout(constant_id = 10) const bool LOW_HALF = false;
// True when a group has fewer than 2 * kUnroll input channels, kUnroll excepted (the first layers
// of the pyramid and of the pose network, depthwise convolutions, the VCN's 12-channel spatial
// convolutions): taps and channels run as one index k = (ky * kw + kx) * cin_g + ci, the packed
// weights' order, kUnroll of them per step. Walking taps outside and channels inside, the
// one-channel remainder loop would run for all or much of each tap, writing every accumulator
// back after each product (pyramid_1.conv_a, 3 input channels, ran at ~3 GMAC/s; the VCN's level-4
// spatial convolutions, 12 channels, took 1.5x the time).
layout(constant_id = 11) const bool FLAT_K = false;
// True for 1x1 convolutions with stride 1 and no padding (the Winograd GEMMs): an output pixel's
// index is its input pixel's, so no invocation divides by the width (on CPU drivers a vector
// division is a loop over the lanes: 24 divisions per lane; dc_conv2's GEMM ~3 % faster).
layout(constant_id = 12) const bool POINTWISE = false;
// INTERLEAVE > 1 (POINTWISE channel-quad input, groups a multiple of it): the groups' inputs are
// interleaved texel by texel in sets of G = INTERLEAVE, x[g/G][c/4][pixel][g%G][4] (a Winograd
// transform's positions, see winograd_input.comp), and so is a channel-quad output (and
// residual), y[g/G][co/4][pixel][g%G][4]. A set's groups run back to back for each block of
// output channels (the fastest workgroup index), so they read and write the same cache lines in
// turn.
layout(constant_id = 13) const uint INTERLEAVE = 1;
// The activation (0 none, 1 ReLU, 2 LeakyReLU; see activation.glsl), a specialization constant
// like the epilogue inputs: as a push constant every output value ran all three under lane masks
// (2484 blends in a Winograd GEMM's epilogue, where it is always none).
layout(constant_id = 14) const uint ACT = 0;
// True when an invocation covers every block of a group and the last holds at most 4 outputs
// (cout_g % 8 in 1..4: the VCN's 12-output spatial convolutions): that block's high half is
// dead code, as with LOW_HALF.
layout(constant_id = 15) const bool TAIL_LOW_HALF = false;
const uint kMaxOB = 4;

// Whether block b of an invocation computes its high 4 outputs.
bool high_half(uint b) { return !LOW_HALF && !(TAIL_LOW_HALF && b == OB - 1u); }

#ifdef DYTANVO_SUBGROUP_SHUFFLE  // the workgroups claimed at run time (claimed_work.glsl)
#define CLAIMED_CONSTANT_ID 16
#define CLAIMED_BINDING 5
#endif

layout(std430, binding = 0) writeonly buffer Out { store_t y[]; };
layout(std430, binding = 0) writeonly buffer Out4 { store_t4 y4[]; };  // OUTPUT_QUADS
#ifdef DYTANVO_WIDE_STORES  // OUTPUT_QUADS with half as many scalars per store (see storage.glsl)
layout(std430, binding = 0) writeonly buffer Out128 { u64vec2 y128[]; };
#endif
layout(binding = 1) uniform samplerBuffer x;  // R32F, or RGBA with INPUT_QUADS
layout(binding = 2) uniform samplerBuffer w4;  // RGBA32F texels: [g][block][ky][kx][ci][8]
layout(std430, binding = 3) readonly buffer Bias { store_t bias[]; };
layout(std430, binding = 4) readonly buffer Residual { store_t res[]; };
layout(std430, binding = 4) readonly buffer Residual4 { store_t4 res4[]; };  // OUTPUT_QUADS

layout(push_constant) uniform Params {
  uint off_y, off_x, off_w, off_b, off_r;  // element offsets (off_w a multiple of 4)
  uint cin_g, H, W;
  uint cout_g, OH, OW;
  uint kh, kw;
  uint stride;    // sh | sw << 16
  uint pad;       // ph | pw << 16
  uint dilation;  // dh | dw << 16
  uint groups;
  uint gstride_x;  // input elements from one group's first channel to the next's
  uint bstride_x, bstride_y, bstride_r;
  float slope;    // LeakyReLU's (ACT = 2)
#ifdef DYTANVO_SUBGROUP_SHUFFLE
  uint grid_x, grid_y, grid_z, counter_base, claims;  // claimed_work.glsl's
#endif
} p;
#ifdef DYTANVO_SUBGROUP_SHUFFLE
#include "claimed_work.glsl"  // after `p`, which it reads
#endif

const uint kMaxPix = 16;  // array bound; the loops run to PIX and are unrolled after specialization
const uint kUnroll = 8;

// The weights of one block for the kUnroll input channels of a step, from texel `base` on: the
// low and high 4 output channels of each channel, texels base + 2u and base + 2u + 1.
void step_weights(uint base, out vec4 lo[kUnroll], out vec4 hi[kUnroll]) {
#ifdef DYTANVO_SUBGROUP_SHUFFLE
  // Lane l fetches texels l and 8 + l; texel k is then lane k % 8 of the first or second fetch.
  const uint lane = gl_SubgroupInvocationID & 7u;
  const vec4 first = texelFetch(w4, int(base + lane)), second = texelFetch(w4, int(base + 8u + lane));
  for (uint u = 0; u < kUnroll; ++u) {
    lo[u] = subgroupShuffle(u < 4u ? first : second, (2u * u) & 7u);
    hi[u] = subgroupShuffle(u < 4u ? first : second, (2u * u + 1u) & 7u);
  }
#else
  for (uint u = 0; u < kUnroll; ++u) {
    lo[u] = texelFetch(w4, int(base + 2u * u));
    hi[u] = texelFetch(w4, int(base + 2u * u + 1u));
  }
#endif
}

// acc += the kUnroll products of one step for one pixel and block. They are summed on their own
// first: that halves the rounding error of long sums (565 channels for dc_conv1), which Winograd
// F(4x4,3x3) needs to stay within 1e-5. Without `high` (a constant once unrolled) the high half
// is dead code.
void add_step(const float v[kUnroll], const vec4 wlo[kUnroll], const vec4 whi[kUnroll], bool high, inout vec4 acc_lo,
              inout vec4 acc_hi) {
  vec4 lo = vec4(v[0]) * wlo[0], hi = vec4(v[0]) * whi[0];
  for (uint u = 1; u < kUnroll; ++u) {
    lo = fma(vec4(v[u]), wlo[u], lo);
    hi = fma(vec4(v[u]), whi[u], hi);
  }
  acc_lo += lo;
  if (high) acc_hi += hi;
}

// acc += one product (the remainder loops).
void add_product(float v, vec4 wlo, vec4 whi, bool high, inout vec4 acc_lo, inout vec4 acc_hi) {
  acc_lo = fma(vec4(v), wlo, acc_lo);
  if (high) acc_hi = fma(vec4(v), whi, acc_hi);
}

// Input at a clamped address, zero outside the image: loading first and then selecting keeps a
// NaN or Inf of the border pixel out of the zero padding.
float padded_input(uint address, bool inside) {
  const float loaded = texelFetch(x, int(address)).x;
  return !PADDED || inside ? loaded : 0.0;
}

// The input of channel plane `channel` (an element index) at (iy, ix), zero outside the image.
float input_at(uint channel, int iy, int ix) {
  const int H = int(p.H), W = int(p.W);
  const bool inside = iy >= 0 && iy < H && ix >= 0 && ix < W;
  return padded_input(channel + uint(PADDED ? clamp(iy, 0, H - 1) * W + clamp(ix, 0, W - 1) : iy * W + ix), inside);
}

// FLAT_K: the next element of k = (ky * kw + kx) * cin_g + ci.
void next_element(inout int ky, inout int kx, inout uint ci) {
  ci += 1u;
  const bool next_tap = ci == p.cin_g;
  ci = next_tap ? 0u : ci;
  kx += next_tap ? 1 : 0;
  const bool next_row = kx == int(p.kw);
  kx = next_row ? 0 : kx;
  ky += next_row ? 1 : 0;
}

void run_workgroup(const uvec3 workgroup) {
  // The groups of an interleaved set vary fastest, then the output-channel blocks (see conv2d.cpp).
  const uint block0 = (workgroup.x / INTERLEAVE) * OB;
  const uint sets = p.groups / INTERLEAVE;
  const uint g = (workgroup.z % sets) * INTERLEAVE + workgroup.x % INTERLEAVE;
  const uint n = workgroup.z / sets;
  const uint npix = p.OH * p.OW;
  const int sh = int(p.stride & 0xffffu), sw = int(p.stride >> 16);
  const int ph = int(p.pad & 0xffffu), pw = int(p.pad >> 16);
  const int dh = int(p.dilation & 0xffffu), dw = int(p.dilation >> 16);
  const int H = int(p.H), W = int(p.W);
  // Read once here: a push constant read after a store is read again (lavapipe cannot tell the
  // storage buffers from the push constants), lane by lane in the epilogue's per-output branches.
  const uint cout_g = p.cout_g;
  const float slope = p.slope;

  // Each block's bias, read before the first branch: every lane reads the same address, which
  // lavapipe then loads once for all lanes (inside a branch or loop it loads lane by lane).
  vec4 bias_lo[kMaxOB], bias_hi[kMaxOB];  // as the accumulators: channels 0-3 and 4-7 of a block
  for (uint b = 0; b < OB; ++b)
    for (uint c = 0; c < 4u; ++c) {
      const uint first_oc = g * p.cout_g, last = p.cout_g - 1u, co = (block0 + b) * 8u + c;
      bias_lo[b][c] = HAS_BIAS ? float(bias[p.off_b + first_oc + min(co, last)]) : 0.0;
      bias_hi[b][c] = HAS_BIAS ? float(bias[p.off_b + first_oc + min(co + 4u, last)]) : 0.0;
    }

  int iy0[kMaxPix], ix0[kMaxPix];
  vec4 acc_lo[kMaxOB][kMaxPix], acc_hi[kMaxOB][kMaxPix];
  const uint first = workgroup.y * gl_WorkGroupSize.x * PIX + gl_LocalInvocationID.x;
  for (uint j = 0; j < PIX; ++j) {
    const uint pix = min(first + j * gl_WorkGroupSize.x, npix - 1);
    iy0[j] = POINTWISE ? 0 : int(pix / p.OW) * sh - ph;
    ix0[j] = POINTWISE ? int(pix) : int(pix % p.OW) * sw - pw;
    for (uint b = 0; b < OB; ++b) acc_lo[b][j] = vec4(0.0), acc_hi[b][j] = vec4(0.0);
  }

  const uint K = p.cin_g * p.kh * p.kw;
  const uint nblocks = (p.cout_g + 7u) / 8u;
  const uint plane = uint(H * W);
  uint wq[kMaxOB];  // vec4 index of each block's weights (a block past the last repeats it)
  for (uint b = 0; b < OB; ++b) wq[b] = (p.off_w >> 2) + ((g * nblocks + min(block0 + b, nblocks - 1u)) * K) * 2u;
  // Element index of this group's first input channel; with INPUT_QUADS a texel index (see
  // INTERLEAVE for the interleaved sets).
  const uint xg = INPUT_QUADS ? (p.off_x + n * p.bstride_x + (g - g % INTERLEAVE) * p.gstride_x) / 4u + g % INTERLEAVE
                              : p.off_x + n * p.bstride_x + g * p.gstride_x;
  const uint quad_plane = INTERLEAVE * plane;  // texels from one channel quad to the next
  if (FLAT_K) {
    // (ky, kx, ci) of element k, advanced without divisions (a vector division is a loop over
    // the lanes on CPU drivers).
    int ky = 0, kx = 0;
    uint ci = 0, k = 0;
    for (; k + kUnroll <= K; k += kUnroll) {
      vec4 wlo[kMaxOB][kUnroll], whi[kMaxOB][kUnroll];
      for (uint b = 0; b < OB; ++b) step_weights(wq[b] + k * 2u, wlo[b], whi[b]);
      int dy[kUnroll], dx[kUnroll];
      uint channel[kUnroll];
      for (uint u = 0; u < kUnroll; ++u) {
        dy[u] = ky * dh, dx[u] = kx * dw, channel[u] = xg + ci * plane;
        next_element(ky, kx, ci);
      }
      for (uint j = 0; j < PIX; ++j) {
        float v[kUnroll];
        for (uint u = 0; u < kUnroll; ++u) v[u] = input_at(channel[u], iy0[j] + dy[u], ix0[j] + dx[u]);
        for (uint b = 0; b < OB; ++b) add_step(v, wlo[b], whi[b], high_half(b), acc_lo[b][j], acc_hi[b][j]);
      }
    }
    for (; k < K; ++k) {
      vec4 wlo[kMaxOB], whi[kMaxOB];
      for (uint b = 0; b < OB; ++b) wlo[b] = texelFetch(w4, int(wq[b] + k * 2u)), whi[b] = texelFetch(w4, int(wq[b] + k * 2u + 1u));
      for (uint j = 0; j < PIX; ++j) {
        const float v = input_at(xg + ci * plane, iy0[j] + ky * dh, ix0[j] + kx * dw);
        for (uint b = 0; b < OB; ++b) add_product(v, wlo[b], whi[b], high_half(b), acc_lo[b][j], acc_hi[b][j]);
      }
      next_element(ky, kx, ci);
    }
  }
  for (int ky = 0; !FLAT_K && ky < int(p.kh); ++ky) {  // taps outside, channels inside
    for (int kx = 0; kx < int(p.kw); ++kx) {
      uint addr[kMaxPix];
      bool inside[kMaxPix];
      for (uint j = 0; j < PIX; ++j) {
        const int iy = iy0[j] + ky * dh, ix = ix0[j] + kx * dw;
        inside[j] = iy >= 0 && iy < H && ix >= 0 && ix < W;
        addr[j] = xg + INTERLEAVE * uint(PADDED ? clamp(iy, 0, H - 1) * W + clamp(ix, 0, W - 1) : iy * W + ix);
      }
      // The accumulators are read once and written once per kUnroll channels (see the top).
      uint ci = 0;
      for (; ci + kUnroll <= p.cin_g; ci += kUnroll) {
        vec4 wlo[kMaxOB][kUnroll], whi[kMaxOB][kUnroll];
        for (uint b = 0; b < OB; ++b) step_weights(wq[b] + ci * 2u, wlo[b], whi[b]);
        // Each pixel's loads sit next to its multiply-adds, so only kUnroll loaded values are
        // live at a time.
        for (uint j = 0; j < PIX; ++j) {
          float v[kUnroll];
          if (INPUT_QUADS) {
            const vec4 q0 = texelFetch(x, int(addr[j] + (ci / 4u) * quad_plane));
            const vec4 q1 = texelFetch(x, int(addr[j] + (ci / 4u + 1u) * quad_plane));
            for (uint u = 0; u < 4u; ++u) v[u] = q0[u], v[u + 4u] = q1[u];
          } else {
            for (uint u = 0; u < kUnroll; ++u) v[u] = padded_input(addr[j] + (ci + u) * plane, inside[j]);
          }
          for (uint b = 0; b < OB; ++b) add_step(v, wlo[b], whi[b], high_half(b), acc_lo[b][j], acc_hi[b][j]);
        }
      }
      for (; INPUT_QUADS && ci < p.cin_g; ci += 4u) {  // the last 4 channels
        vec4 wlo[kMaxOB][4], whi[kMaxOB][4];
        for (uint b = 0; b < OB; ++b)
          for (uint u = 0; u < 4u; ++u)
            wlo[b][u] = texelFetch(w4, int(wq[b] + (ci + u) * 2u)), whi[b][u] = texelFetch(w4, int(wq[b] + (ci + u) * 2u + 1u));
        for (uint j = 0; j < PIX; ++j) {
          const vec4 q = texelFetch(x, int(addr[j] + (ci / 4u) * quad_plane));
          for (uint b = 0; b < OB; ++b)
            for (uint u = 0; u < 4u; ++u) add_product(q[u], wlo[b][u], whi[b][u], high_half(b), acc_lo[b][j], acc_hi[b][j]);
        }
      }
      for (; !INPUT_QUADS && ci < p.cin_g; ++ci) {
        vec4 wlo[kMaxOB], whi[kMaxOB];
        for (uint b = 0; b < OB; ++b) wlo[b] = texelFetch(w4, int(wq[b] + ci * 2u)), whi[b] = texelFetch(w4, int(wq[b] + ci * 2u + 1u));
        for (uint j = 0; j < PIX; ++j) {
          const float v = padded_input(addr[j] + ci * plane, inside[j]);
          for (uint b = 0; b < OB; ++b) add_product(v, wlo[b], whi[b], high_half(b), acc_lo[b][j], acc_hi[b][j]);
        }
      }
      for (uint b = 0; b < OB; ++b) wq[b] += p.cin_g * 2u;
    }
  }

  if (OUTPUT_QUADS) {
    const uint y4b = (p.off_y + n * p.bstride_y) / 4u, r4b = (p.off_r + n * p.bstride_r) / 4u;
    for (uint b = 0; b < OB; ++b)
    for (uint j = 0; j < PIX; ++j)
    for (uint h = 0; h < 2u; ++h) {
      const uint pix = first + j * gl_WorkGroupSize.x;
      const uint co = (block0 + b) * 8u + h * 4u;
      if (pix >= npix || co >= cout_g) continue;
      vec4 v = h == 0u ? acc_lo[b][j] : acc_hi[b][j];
      if (HAS_BIAS) v += h == 0u ? bias_lo[b] : bias_hi[b];
      const uint quad = set_texel(g, INTERLEAVE, cout_g / 4u, co / 4u, npix, pix);
      if (HAS_RESIDUAL) v += vec4(res4[r4b + quad]);
      v = activate(v, ACT, slope);
#ifdef DYTANVO_WIDE_STORES
      y128[y4b + quad] = wide2(v);
#else
      y4[y4b + quad] = store_t4(v);
#endif
    }
    return;
  }
  const uint yb = p.off_y + n * p.bstride_y, rb = p.off_r + n * p.bstride_r;
  for (uint b = 0; b < OB; ++b)
  for (uint j = 0; j < PIX; ++j) {
    const uint pix = first + j * gl_WorkGroupSize.x;
    for (uint c = 0; c < 8u; ++c) {
      const uint co = (block0 + b) * 8u + c;
      if (pix >= npix || co >= cout_g) continue;
      const uint oc = g * cout_g + co;
      float v = c < 4u ? acc_lo[b][j][c] : acc_hi[b][j][c - 4u];
      if (HAS_BIAS) v += c < 4u ? bias_lo[b][c] : bias_hi[b][c - 4u];
      const uint plane_index = oc * npix + pix;
      if (HAS_RESIDUAL) v += float(res[rb + plane_index]);
      v = activate(v, ACT, slope);
      y[yb + plane_index] = store_t(v);
    }
  }
}

#ifdef DYTANVO_SUBGROUP_SHUFFLE
CLAIMED_MAIN(run_workgroup)
#else
void main() { run_workgroup(gl_WorkGroupID); }
#endif
