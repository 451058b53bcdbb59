#include "runtime/ops/conv2d.h"

#include <algorithm>
#include <array>
#include <cstdlib>

#include "runtime/context.h"
#include "runtime/error.h"
#include "runtime/ops/checks.h"
#include "runtime/ops/variants.h"

namespace dytanvo::rt::ops {
namespace {

constexpr int kBlock = 8;  // output channels per invocation (two vec4s)
constexpr int kUnroll = 8;  // input channels per step (conv2d.comp's kUnroll)

// Work shape per device (Tuning): on CPU drivers (lavapipe) a workgroup is one SIMD batch of 8
// lanes running on one thread, so small groups balance best and more pixels per lane amortise the
// per-lane loads; GPUs want wide groups.
struct WorkShape {
  uint32_t local, pixels;
};

// Pixels that workgroups of `local` lanes with `pixels` each cover, whole workgroups.
uint64_t covered(uint64_t output_pixels, uint32_t local, uint32_t pixels) {
  const uint64_t per_group = uint64_t(local) * pixels;
  return (output_pixels + per_group - 1) / per_group * per_group;
}

// Lanes past the last pixel idle through the last workgroup. Where the preferred pixels per lane
// would idle more than 5 % of the lanes, one more or one fewer (whichever idles fewer) takes their
// place (docs/kernels.md, "Work shape").
uint32_t pixels_per_lane(uint64_t output_pixels, uint32_t local, uint32_t preferred) {
  auto idle = [&](uint32_t p) { return covered(output_pixels, local, p) - output_pixels; };
  if (idle(preferred) * 20 <= covered(output_pixels, local, preferred)) return preferred;
  uint32_t best = preferred;
  for (uint32_t p : {preferred - 1, preferred + 1})
    if (idle(p) < idle(best)) best = p;
  return best;
}

// Small maps (the pose network's last stages are 4x5 and 2x3) get fewer pixels per lane, so
// lanes are not left idle; on CPU drivers larger ones as pixels_per_lane says, unless
// DYTANVO_CONV_PIX sets the count.
WorkShape work_shape(const Context& ctx, uint64_t output_pixels) {
  const Tuning& t = ctx.tuning();
  WorkShape s{t.conv_local, std::min<uint32_t>(t.forced_conv_pixels ? t.forced_conv_pixels : t.conv_pixels, 16)};
  const uint64_t needed = (output_pixels + s.local - 1) / s.local;
  if (needed <= s.pixels)
    s.pixels = uint32_t(std::max<uint64_t>(needed, 1));
  else if (t.conv_cpu_work_shapes && !t.forced_conv_pixels)
    s.pixels = pixels_per_lane(output_pixels, s.local, s.pixels);
  return s;
}

// Blocks of 8 output channels per invocation (1, 2 or 4): each input load feeds 8 per block. On
// CPU drivers 4 blocks from 32 outputs per group, 2 from 9, else 1 (measured: docs/kernels.md,
// "Work shape"); GPUs keep 1 until measured. Tuning::forced_conv_blocks overrides.
uint32_t output_blocks(const Context& ctx, int cout_g) {
  const Tuning& t = ctx.tuning();
  if (t.forced_conv_blocks) return t.forced_conv_blocks;
  return !t.conv_cpu_work_shapes ? 1 : cout_g >= 4 * kBlock ? 4 : cout_g > kBlock ? 2 : 1;
}

// The conv2d_shuffle variant (see conv2d.comp) on CPU drivers: it needs compute-stage subgroup
// shuffles and subgroups of 8 lanes or more that a workgroup fills (lanes 0-7 fetch a step's
// weights for the others), and subgroup ballot (it claims its workgroups, shaders/claimed_work.glsl).
// GPUs keep the plain variant until measured.
// DYTANVO_CONV_SHUFFLE=0|1 overrides.
bool shuffle_weights(const Context& ctx, uint32_t local) {
  const auto& info = ctx.info();
  const bool supported = info.subgroup_shuffle && info.subgroup_ballot && info.subgroup_size >= 8 && local % 8 == 0;
  const std::optional<bool> forced = ctx.tuning().conv_shuffle;
  if (!forced) return supported && info.is_cpu();
  if (*forced && !supported)
    throw RuntimeError("DYTANVO_CONV_SHUFFLE=1: device " + info.name + " lacks compute subgroup shuffles in " +
                       "subgroups of 8 or more lanes filled by the " + std::to_string(local) +
                       "-invocation workgroups, or subgroup ballot");
  return *forced;
}

uint32_t pack2(int lo, int hi) { return uint32_t(lo) | (uint32_t(hi) << 16); }

// At most how many loop passes one conv2d.comp workgroup runs (every pass of every loop that
// is not unrolled, each loop's last, exiting pass included; see Dispatch::loop_iterations): the
// taps' loops and per tap the channel loops (steps of kUnroll, then the remainder).
uint32_t loop_passes(int kh, int kw, int cin_g, bool flat_k) {
  const uint32_t remainder = kUnroll + 1, steps = 1;  // the remainder loops' passes, the step loop's exit pass
  if (flat_k) return uint32_t(kh * kw * cin_g / kUnroll) + steps + remainder;
  return uint32_t(kh) * (1 + uint32_t(kw) * (uint32_t(cin_g / kUnroll) + steps + 2 + remainder)) + 1;
}

// Blocks per invocation and pixels per lane of one dispatch.
struct Split {
  uint32_t ob, pixels;
};

// What a conv2d dispatch covers: output-channel blocks, output pixels, lanes per workgroup, groups
// per interleaved set, and the sets of all batch items.
struct DispatchExtent {
  uint32_t nblocks;
  uint64_t pixels;
  uint32_t local, interleave, sets;

  // Output-channel blocks are the fastest-varying workgroup index, so consecutive workgroups
  // (which CPU drivers run back to back) read the same input pixels while they are in cache;
  // with interleaved groups the x index is (block, group of the set), the set's groups fastest,
  // so they read and write the cache lines they share in turn.
  std::array<uint32_t, 3> grid(Split s) const {
    const uint64_t per_group = uint64_t(local) * s.pixels;
    return {(nblocks + s.ob - 1) / s.ob * interleave, uint32_t((pixels + per_group - 1) / per_group), sets};
  }
  uint64_t workgroups(Split s) const {
    const auto g = grid(s);
    return uint64_t(g[0]) * g[1] * g[2];
  }
};

// CPU drivers give each thread a contiguous share of a dispatch's workgroups, so a dispatch of
// fewer workgroups than twice the threads leaves threads idle (the coarsest level's conv6_4 was
// one workgroup: one thread of two idle; conv6_2 three, 2 + 1). There fewer blocks per
// invocation (halved) or fewer pixels per lane (down to half) take their place where the busiest
// thread then has less work (its workgroups x blocks x pixels), the larger workgroups on a tie.
// The sums stay the same, so the results are bit-identical. Left alone where
// DYTANVO_CONV_OB or DYTANVO_CONV_PIX force the split.
Split balance_small_dispatch(const Context& ctx, Split chosen, const DispatchExtent& extent) {
  const Tuning& t = ctx.tuning();
  if (!t.conv_cpu_work_shapes || t.forced_conv_blocks || t.forced_conv_pixels) return chosen;
  const uint64_t threads = t.driver_threads;
  if (extent.workgroups(chosen) >= 2 * threads) return chosen;
  auto busiest = [&](Split s) { return (extent.workgroups(s) + threads - 1) / threads * s.ob * s.pixels; };
  Split best = chosen;
  for (uint32_t ob = chosen.ob; ob >= 1; ob /= 2)
    for (uint32_t px = chosen.pixels; px >= 1 && 2 * px >= chosen.pixels; --px) {
      const Split s{ob, px};
      if (busiest(s) < busiest(best)) best = s;
    }
  return best;
}

}  // namespace

bool wide_stores(const Program& program) {
  return program.context().tuning().wide_stores && program.storage() == Element::F32;
}

uint64_t conv2d_lane_pixels(const Context& ctx, uint64_t output_pixels) {
  const WorkShape s = work_shape(ctx, output_pixels);
  return covered(output_pixels, s.local, s.pixels);
}

Conv2dWeights conv2d_weights(Program& program, const std::string& name, std::span<const float> weight,
                             std::span<const float> bias, int cout, int cin, Conv2dGeometry g) {
  if (g.groups <= 0 || cin % g.groups != 0 || cout % g.groups != 0)
    throw RuntimeError(name + ": groups=" + std::to_string(g.groups) + " must divide cin=" + std::to_string(cin) +
                       " and cout=" + std::to_string(cout));
  if (g.kh <= 0 || g.kw <= 0 || g.stride_h <= 0 || g.stride_w <= 0 || g.dil_h <= 0 || g.dil_w <= 0 || g.pad_h < 0 ||
      g.pad_w < 0 || g.kh > 0xffff || g.pad_h > 0xffff || g.pad_w > 0xffff || g.stride_h > 0xffff || g.stride_w > 0xffff ||
      g.dil_h > 0xffff || g.dil_w > 0xffff)
    throw RuntimeError(name + ": invalid kernel size, stride, padding or dilation");
  const int cin_g = cin / g.groups, cout_g = cout / g.groups;
  const size_t taps = size_t(cin_g) * g.kh * g.kw;
  expect_size(name + ".weight", weight.size(), size_t(cout) * taps);
  if (!bias.empty()) expect_size(name + ".bias", bias.size(), size_t(cout));

  // Packed as [group][block of 8 output channels][ky][kx][ci][8]: the kernel walks taps
  // outside and input channels inside, reading the 8 weights of a step as two vec4s.
  const int blocks = (cout_g + kBlock - 1) / kBlock;
  const size_t kernel_taps = size_t(g.kh) * g.kw;
  std::vector<float> packed(size_t(g.groups) * blocks * taps * kBlock, 0.0f);
  for (int grp = 0; grp < g.groups; ++grp)
    for (int co = 0; co < cout_g; ++co) {
      const float* src = weight.data() + size_t(grp * cout_g + co) * taps;  // [ci][ky][kx]
      float* dst = packed.data() + (size_t(grp * blocks + co / kBlock) * taps) * kBlock + co % kBlock;
      for (int ci = 0; ci < cin_g; ++ci)
        for (size_t t = 0; t < kernel_taps; ++t) dst[(t * cin_g + ci) * kBlock] = src[ci * kernel_taps + t];
    }
  Conv2dWeights w;
  w.packed = program.flat_constant(name + ".weight", std::move(packed));
  w.bias = bias_constant(program, name, bias);
  w.cout = cout;
  w.cin = cin;
  w.geometry = g;
  return w;
}

Shape conv2d_output_shape(const Shape& in, const Conv2dWeights& w) {
  const auto& g = w.geometry;
  const int oh = (in.h + 2 * g.pad_h - g.dil_h * (g.kh - 1) - 1) / g.stride_h + 1;
  const int ow = (in.w + 2 * g.pad_w - g.dil_w * (g.kw - 1) - 1) / g.stride_w + 1;
  return {in.n, w.cout, oh, ow};
}

double conv2d_macs(const Shape& in, const Conv2dWeights& w) {
  const Shape out = conv2d_output_shape(in, w);
  return double(out.numel()) * (w.cin / w.geometry.groups) * w.geometry.kh * w.geometry.kw;
}

void conv2d(Program& program, const std::string& name, const Tensor& x, const Conv2dWeights& w, const Tensor& out,
            Epilogue epilogue, const Tensor* residual, const Conv2dLayout& layout) {
  const auto& g = w.geometry;
  const int cin_g = w.cin / g.groups, cout_g = w.cout / g.groups;
  const int group_stride = layout.group_stride == 0 ? cin_g : layout.group_stride;
  if (group_stride < cin_g)
    throw RuntimeError(name + ": input group stride " + std::to_string(group_stride) + " is less than the " +
                       std::to_string(cin_g) + " input channels per group");
  const int interleave = layout.interleave;
  if (!(interleave == 1 || interleave == 2 || interleave == 4) || g.groups % interleave != 0)
    throw RuntimeError(name + ": groups interleaved in sets of " + std::to_string(interleave) +
                       ": the set must be 1, 2 or 4 and divide the " + std::to_string(g.groups) + " groups");
  expect_channels(name, "input", x, (g.groups - interleave) * group_stride + interleave * cin_g);
  const Shape want = conv2d_output_shape(x.shape(), w);
  if (want.h <= 0 || want.w <= 0)
    throw RuntimeError(name + ": input " + x.shape().str() + " is too small for the kernel");
  expect_shape(name, "output", out, want);
  if (residual) expect_shape(name, "residual", *residual, want);

  Dispatch d;
  d.name = name;
  const WorkShape shape = work_shape(program.context(), uint64_t(want.h) * want.w);
  d.shader = shuffle_weights(program.context(), shape.local) ? "conv2d_shuffle" : "conv2d";
  if (layout.output == ChannelLayout::ChannelQuads) d.shader = with_wide_stores(program, d.shader);
  d.local_size = {shape.local, 1, 1};
  const bool padded = g.pad_h > 0 || g.pad_w > 0;  // without padding every tap is inside the input
  const bool quads = layout.input == ChannelLayout::ChannelQuads;
  if (quads && (padded || cin_g % 4 != 0 || group_stride % 4 != 0 || x.batch_stride() % 4 != 0))
    throw RuntimeError(name + ": channel-quad input needs no padding and input channels per group (" +
                       std::to_string(cin_g) + "), group stride and batch stride in multiples of 4");
  const bool out_quads = layout.output == ChannelLayout::ChannelQuads;
  auto whole_quads = [](const Tensor& t) { return t.offset_in_slot() % 4 == 0 && t.batch_stride() % 4 == 0; };
  if (out_quads && (cout_g % 4 != 0 || !whole_quads(out) || (residual && !whole_quads(*residual))))
    throw RuntimeError(name + ": channel-quad output needs output channels per group (" + std::to_string(cout_g) +
                       ") in multiples of 4, and output and residual starting on a quad");
  const DispatchExtent extent{uint32_t((cout_g + kBlock - 1) / kBlock), uint64_t(want.h) * want.w, shape.local,
                              uint32_t(interleave), uint32_t(x.n() * g.groups / interleave)};
  const Split split =
      balance_small_dispatch(program.context(), {output_blocks(program.context(), cout_g), shape.pixels}, extent);
  // Taps and channels as one index (see conv2d.comp) where a tap's channels are fewer than a step
  // or leave a remainder of a step or more than half of one.
  const bool flat_k = !quads && cin_g < 2 * kUnroll && cin_g != kUnroll;
  const bool pointwise = g.kh == 1 && g.kw == 1 && g.stride_h == 1 && g.stride_w == 1 && !padded;
  const bool tail_low_half = split.ob == extent.nblocks && cout_g % kBlock != 0 && cout_g % kBlock <= kBlock / 2;
  if (interleave != 1 && (!quads || !pointwise))
    throw RuntimeError(name + ": interleaved groups need a pointwise convolution (1x1, stride 1, no padding) "
                       "with channel-quad input");
  d.constants = {split.pixels, padded ? 1u : 0u, quads ? 1u : 0u, split.ob, out_quads ? 1u : 0u, w.bias ? 1u : 0u,
                 residual ? 1u : 0u, cout_g <= kBlock / 2 ? 1u : 0u, flat_k ? 1u : 0u, pointwise ? 1u : 0u,
                 uint32_t(interleave), uint32_t(epilogue.act), tail_low_half ? 1u : 0u};
  d.bindings = {{out, true}, {x, false, true, quads ? 4 : 1}, {w.packed, false, true, 4}, {w.bias ? *w.bias : w.packed, false},
                {residual ? *residual : x, false}};
  d.push = {uint32_t(cin_g), uint32_t(x.h()), uint32_t(x.w()),
            uint32_t(cout_g), uint32_t(want.h), uint32_t(want.w),
            uint32_t(g.kh), uint32_t(g.kw),
            pack2(g.stride_h, g.stride_w), pack2(g.pad_h, g.pad_w), pack2(g.dil_h, g.dil_w),
            uint32_t(g.groups), uint32_t(uint64_t(group_stride) * x.h() * x.w()),
            uint32_t(x.batch_stride()), uint32_t(out.batch_stride()), uint32_t(residual ? residual->batch_stride() : 0),
            f32_bits(epilogue.slope)};
  d.groups = extent.grid(split);
  d.claimable = d.shader.starts_with("conv2d_shuffle");  // the variants that include shaders/claimed_work.glsl
  d.loop_iterations = loop_passes(g.kh, g.kw, cin_g, flat_k);
  program.add(std::move(d));
}

}  // namespace dytanvo::rt::ops
