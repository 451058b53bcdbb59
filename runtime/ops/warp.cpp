#include "runtime/ops/warp.h"

#include "runtime/error.h"
#include "runtime/ops/checks.h"
#include "runtime/ops/variants.h"

namespace dytanvo::rt::ops {
namespace {

constexpr uint32_t kLocalSize = 64;
constexpr uint32_t kChunk = 32;  // channels per invocation

}  // namespace

void warp(Program& program, const std::string& name, const Tensor& features, const Tensor& flow, const Tensor& out,
          WarpOptions o) {
  const Shape& s = features.shape();
  if (s.numel() == 0) throw RuntimeError(name + ": features '" + features.name() + "' are empty");
  expect_shape(name, "flow", flow, {s.n, 2, s.h, s.w});
  expect_shape(name, "output", out, s);
  if (o.mask_out) expect_shape(name, "mask", *o.mask_out, {s.n, 1, s.h, s.w});

  Dispatch d;
  d.name = name;
  d.shader = o.output == ChannelLayout::ChannelQuads ? with_wide_stores(program, "warp") : "warp";
  d.local_size = {kLocalSize, 1, 1};
  const bool quads = o.output == ChannelLayout::ChannelQuads;
  if (quads && (s.c % 4 != 0 || out.offset_in_slot() % 4 != 0 || out.batch_stride() % 4 != 0))
    throw RuntimeError(name + ": output '" + out.name() + "' in channel quads needs a multiple of 4 channels (not " +
                       std::to_string(s.c) + ") and a tensor starting on a quad");
  d.constants = {quads ? 1u : 0u};
  d.bindings = {{out, true}, {features, false, true}, {flow, false}, {o.mask_out ? *o.mask_out : out, true}};
  const uint32_t flags = (o.mode == WarpMode::Rigidmask ? 1u : 0u) | (o.mask_out ? 2u : 0u);
  d.push = {uint32_t(s.c), uint32_t(s.h), uint32_t(s.w), kChunk,
            uint32_t(out.batch_stride()), uint32_t(features.batch_stride()), uint32_t(flow.batch_stride()),
            uint32_t(o.mask_out ? o.mask_out->batch_stride() : 0), flags, f32_bits(o.scale)};
  d.groups = {uint32_t((uint64_t(s.h) * s.w + kLocalSize - 1) / kLocalSize), uint32_t((s.c + kChunk - 1) / kChunk),
              uint32_t(s.n)};
  program.add(std::move(d));
}

}  // namespace dytanvo::rt::ops
