#include "runtime/ops/pool.h"

#include <algorithm>

#include "runtime/error.h"
#include "runtime/ops/checks.h"

namespace dytanvo::rt::ops {
namespace {

constexpr uint32_t kLocalSize = 64;
constexpr uint32_t kChannelsPerInvocation = 8;

uint32_t pack2(int lo, int hi) { return uint32_t(lo) | (uint32_t(hi) << 16); }

// PyTorch's pooling_output_shape.
int pooled_size(int in, int k, int pad, int stride, int dilation, bool ceil_mode) {
  const int64_t span = int64_t(in) + 2 * pad - int64_t(dilation) * (k - 1) - 1 + (ceil_mode ? stride - 1 : 0);
  int64_t out = (span >= 0 ? span / stride : -((-span + stride - 1) / stride)) + 1;
  if (ceil_mode && (out - 1) * stride >= int64_t(in) + pad) --out;
  return int(out);
}

}  // namespace

Shape pool_output_shape(const Shape& in, const PoolGeometry& g) {
  return {in.n, in.c, pooled_size(in.h, g.kh, g.pad_h, g.stride_h, g.dil_h, g.ceil_mode),
          pooled_size(in.w, g.kw, g.pad_w, g.stride_w, g.dil_w, g.ceil_mode)};
}

void pool(Program& program, const std::string& name, PoolMode mode, const Tensor& x, const Tensor& out,
          const PoolGeometry& g) {
  if (g.kh <= 0 || g.kw <= 0 || g.stride_h <= 0 || g.stride_w <= 0 || g.pad_h < 0 || g.pad_w < 0 || g.dil_h <= 0 ||
      g.dil_w <= 0 || g.kh > 0xffff || g.kw > 0xffff || g.stride_h > 0xffff || g.stride_w > 0xffff ||
      g.dil_h > 0xffff || g.dil_w > 0xffff)
    throw RuntimeError(name + ": invalid pooling kernel size, stride, padding or dilation");
  if (2 * g.pad_h > g.kh || 2 * g.pad_w > g.kw)
    throw RuntimeError(name + ": padding (" + std::to_string(g.pad_h) + ", " + std::to_string(g.pad_w) +
                       ") must be at most half the kernel size (" + std::to_string(g.kh) + ", " +
                       std::to_string(g.kw) + ")");
  if (mode == PoolMode::Avg && (g.dil_h != 1 || g.dil_w != 1))
    throw RuntimeError(name + ": average pooling has no dilation");
  const Shape want = pool_output_shape(x.shape(), g);
  if (want.h <= 0 || want.w <= 0)
    throw RuntimeError(name + ": input '" + x.name() + "' " + x.shape().str() + " is too small for the pooling window");
  expect_shape(name, "output", out, want);

  const uint64_t plane = uint64_t(want.h) * want.w;
  const uint64_t pixel_groups = (plane + kLocalSize - 1) / kLocalSize;
  if (pixel_groups > 65535 || uint64_t(x.c()) * x.shape().plane() >= (uint64_t(1) << 32))
    throw RuntimeError(name + ": input '" + x.name() + "' " + x.shape().str() + " is too large");

  Dispatch d;
  d.name = name;
  d.shader = "pool";
  d.local_size = {kLocalSize, 1, 1};
  d.constants = {uint32_t(mode)};
  d.bindings = {{out, true}, {x, false}};
  d.push = {uint32_t(want.c), kChannelsPerInvocation, uint32_t(x.h()), uint32_t(x.w()), uint32_t(want.h), uint32_t(want.w),
            pack2(g.kh, g.kw), pack2(g.stride_h, g.stride_w), pack2(g.pad_h, g.pad_w), pack2(g.dil_h, g.dil_w),
            uint32_t(x.batch_stride()), uint32_t(out.batch_stride()), g.count_include_pad ? 1u : 0u};
  d.groups = {uint32_t(pixel_groups), (uint32_t(want.c) + kChannelsPerInvocation - 1) / kChannelsPerInvocation,
              uint32_t(x.n())};
  program.add(std::move(d));
}

}  // namespace dytanvo::rt::ops
