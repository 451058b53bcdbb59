// resize: PyTorch F.interpolate for 4-D NCHW tensors, bilinear (align_corners False or True)
// and nearest ('nearest', the legacy floor rule), to a given output size or by a scale factor
// (recompute_scale_factor unset, so the given factor drives the coordinate mapping); or OpenCV's
// cv::resize INTER_LINEAR of float images. Optional fused epilogue: out = multiply * resize(x)
// [+ add]. Input and output may be views (channel slices of larger tensors); the source may be
// a window of the input (a crop, then the resize).
#pragma once

#include <string>
#include <vector>

#include "runtime/program.h"

namespace dytanvo::rt::ops {

enum class ResizeMode { Nearest = 0, Bilinear = 1 };

struct ResizeOptions {
  ResizeMode mode = ResizeMode::Bilinear;
  bool align_corners = false;  // bilinear only
  // PyTorch's scale_factor per axis; 0 means "an output size was given" (scale = in/out).
  // When set, the output must have resize_output_shape(x, scale_h, scale_w).
  double scale_h = 0, scale_w = 0;
  float multiply = 1.0f;  // fused output multiply, e.g. 2 for "resize flow then x2"
  // cv::resize(INTER_LINEAR) coordinates and weights instead of PyTorch's (bilinear only; the
  // scale factors, when given, are cv::resize's fx, fy).
  bool opencv = false;
  // The source window (rows, columns) of the input; empty: the whole input.
  int window_y = 0, window_x = 0, window_h = 0, window_w = 0;
};

// floor(in * scale) per axis (computed in double, as F.interpolate does).
Shape resize_output_shape(const Shape& input, double scale_h, double scale_w);

// Per output index along one axis, (i0, i1, w0, w1) appended to `table`: value = w0 * x[i0] +
// w1 * x[i1] (nearest: i0 only), with PyTorch's index and weight arithmetic; scale as above.
void resize_axis_table(std::vector<float>& table, ResizeMode mode, bool align_corners, int in, int out,
                       double scale = 0);

// The same for cv::resize INTER_LINEAR of a float image: ratio 1 / scale (scale = out / in when
// not given), source coordinate float((d + 0.5) ratio - 0.5), weights from its fraction, clamped
// to the border as OpenCV clamps them.
void opencv_linear_axis_table(std::vector<float>& table, int in, int out, double scale = 0);

// out = multiply * interpolate(x) (+ add, which must have out's shape). out.n/c must equal x's.
void resize(Program& program, const std::string& name, const Tensor& x, const Tensor& out, ResizeOptions options = {},
            const Tensor* add = nullptr);

}  // namespace dytanvo::rt::ops
