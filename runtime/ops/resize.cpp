#include "runtime/ops/resize.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "runtime/error.h"
#include "runtime/ops/checks.h"
#include "runtime/ops/variants.h"

namespace dytanvo::rt::ops {
namespace {

constexpr uint32_t kLocalSize = 64;
constexpr uint32_t kChannelsPerInvocation = 8;

}  // namespace

// Built on the host with torch 1.13's CPU arithmetic, so the index conventions are exact: the
// ratio is float32 (in/out, (in-1)/(out-1) with align_corners, or float32(1/scale) when a scale
// factor is given); the bilinear source coordinate is evaluated in double from that float ratio
// and the weight rounded to float (measured against torch 1.13: bit-identical weights); an axis
// whose size does not change is the identity.
void resize_axis_table(std::vector<float>& t, ResizeMode mode, bool align_corners, int in, int out, double scale) {
  if (mode == ResizeMode::Nearest) {
    for (int d = 0; d < out; ++d) {
      int64_t src;
      if (out == in) {
        src = d;
      } else if (out == 2 * in) {
        src = d >> 1;
      } else {
        const float s = scale > 0 ? float(1.0 / scale) : float(in) / float(out);
        src = std::min<int64_t>(int64_t(std::floor(float(d) * s)), in - 1);
      }
      t.insert(t.end(), {float(src), float(src), 1.0f, 0.0f});
    }
    return;
  }
  float ratio;
  if (align_corners)
    ratio = out > 1 ? float(in - 1) / float(out - 1) : 0.0f;
  else
    ratio = scale > 0 ? float(1.0 / scale) : float(in) / float(out);
  for (int d = 0; d < out; ++d) {
    if (out == in) {
      t.insert(t.end(), {float(d), float(d), 1.0f, 0.0f});
      continue;
    }
    double src = align_corners ? double(ratio) * d : double(ratio) * (d + 0.5) - 0.5;
    if (!align_corners && src < 0) src = 0;
    const int64_t i0 = int64_t(src);
    const int64_t i1 = i0 < in - 1 ? i0 + 1 : i0;
    const float l1 = float(std::clamp(src - double(i0), 0.0, 1.0));
    t.insert(t.end(), {float(i0), float(i1), 1.0f - l1, l1});
  }
}

void opencv_linear_axis_table(std::vector<float>& t, int in, int out, double scale) {
  const double ratio = 1.0 / (scale > 0 ? scale : double(out) / double(in));
  for (int d = 0; d < out; ++d) {
    float f = float((d + 0.5) * ratio - 0.5);
    int s = int(std::floor(f));
    f -= float(s);
    if (s < 0) f = 0, s = 0;
    if (s >= in - 1) f = 0, s = in - 1;
    t.insert(t.end(), {float(s), float(std::min(s + 1, in - 1)), 1.0f - f, f});
  }
}

// Adds `offset` to the source indices of the table entries in [first, last) (words).
void shift_table_indices(std::vector<float>& t, size_t first, size_t last, int offset) {
  for (size_t i = first; i < last; i += 4) t[i] += float(offset), t[i + 1] += float(offset);
}

Shape resize_output_shape(const Shape& in, double scale_h, double scale_w) {
  return {in.n, in.c, int(std::floor(double(in.h) * scale_h)), int(std::floor(double(in.w) * scale_w))};
}

void resize(Program& program, const std::string& name, const Tensor& x, const Tensor& out, ResizeOptions o,
            const Tensor* add) {
  if (x.h() <= 0 || x.w() <= 0 || out.h() <= 0 || out.w() <= 0)
    throw RuntimeError(name + ": resize of input '" + x.name() + "' " + x.shape().str() + " to output '" + out.name() +
                       "' " + out.shape().str() + " has an empty spatial size");
  if ((o.scale_h > 0) != (o.scale_w > 0) || o.scale_h < 0 || o.scale_w < 0)
    throw RuntimeError(name + ": give both scale factors (> 0) or neither");
  if (o.opencv && o.mode != ResizeMode::Bilinear) throw RuntimeError(name + ": OpenCV coordinates are bilinear only");
  const bool windowed = o.window_h > 0 || o.window_w > 0;
  const int in_h = windowed ? o.window_h : x.h(), in_w = windowed ? o.window_w : x.w();
  if (windowed && (o.window_y < 0 || o.window_x < 0 || in_h <= 0 || in_w <= 0 || o.window_y + in_h > x.h() ||
                   o.window_x + in_w > x.w()))
    throw RuntimeError(name + ": window " + std::to_string(in_w) + "x" + std::to_string(in_h) + " at (" +
                       std::to_string(o.window_x) + ", " + std::to_string(o.window_y) + ") is outside input '" +
                       x.name() + "' " + x.shape().str());
  const Shape source{x.n(), x.c(), in_h, in_w};
  const Shape want = o.scale_h > 0 ? resize_output_shape(source, o.scale_h, o.scale_w)
                                   : Shape{x.n(), x.c(), out.h(), out.w()};
  expect_shape(name, "output", out, want);
  if (add) expect_shape(name, "add", *add, want);
  if (x.h() >= (1 << 24) || x.w() >= (1 << 24))
    throw RuntimeError(name + ": input '" + x.name() + "' is too large for float indices");

  std::vector<float> table;
  table.reserve(size_t(want.w + want.h) * 4);
  if (o.opencv) {
    opencv_linear_axis_table(table, in_w, want.w, o.scale_w);
    opencv_linear_axis_table(table, in_h, want.h, o.scale_h);
  } else {
    resize_axis_table(table, o.mode, o.align_corners, in_w, want.w, o.scale_w);
    resize_axis_table(table, o.mode, o.align_corners, in_h, want.h, o.scale_h);
  }
  shift_table_indices(table, 0, size_t(want.w) * 4, o.window_x);
  shift_table_indices(table, size_t(want.w) * 4, table.size(), o.window_y);
  // fp32 in every program: it holds source indices, exact only in fp32.
  const Tensor t = program.flat_constant(name + ".table", std::move(table), Element::F32);

  const uint64_t plane = uint64_t(want.h) * want.w;
  // 4 pixels of a row per invocation, stored as one (see resize.comp's ROWS).
  const bool rows = want.w % 4 == 0 && out.offset_in_slot() % 4 == 0 && out.batch_stride() % 4 == 0;
  const uint64_t per_group = uint64_t(kLocalSize) * (rows ? 4 : 1);
  const uint64_t pixel_groups = (plane + per_group - 1) / per_group;
  if (pixel_groups > 65535 || uint64_t(want.c) * plane >= (uint64_t(1) << 32))
    throw RuntimeError(name + ": output '" + out.name() + "' " + want.str() + " is too large");

  Dispatch d;
  d.name = name;
  d.shader = rows ? with_wide_stores(program, "resize") : "resize";
  d.local_size = {kLocalSize, 1, 1};
  d.constants = {uint32_t(o.mode), add ? 1u : 0u, rows ? 1u : 0u};
  d.bindings = {{out, true}, {x, false, true}, {.tensor = t, .always_f32 = true}, {add ? *add : x, false, true}};
  d.push = {uint32_t(want.c), kChannelsPerInvocation, uint32_t(x.h()), uint32_t(x.w()), uint32_t(want.h), uint32_t(want.w),
            uint32_t(x.batch_stride()), uint32_t(out.batch_stride()), uint32_t(add ? add->batch_stride() : 0),
            f32_bits(o.multiply)};
  d.groups = {uint32_t(pixel_groups), (uint32_t(want.c) + kChannelsPerInvocation - 1) / kChannelsPerInvocation,
              uint32_t(x.n())};
  program.add(std::move(d));
}

}  // namespace dytanvo::rt::ops
