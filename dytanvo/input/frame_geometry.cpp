#include "dytanvo/input/frame_geometry.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "dytanvo/input/input_error.h"

namespace dytanvo {
namespace {

std::string join(const std::vector<int>& values) {
  std::string out;
  for (int v : values) {
    if (!out.empty()) out += '|';
    out += std::to_string(v);
  }
  return out;
}

bool contains(const std::vector<int>& values, int v) {
  return std::find(values.begin(), values.end(), v) != values.end();
}

std::optional<int> parse_positive_int(std::string_view s) {
  if (s.empty() || s.size() > 6 || s[0] == '0') return std::nullopt;  // no signs, no leading zeros
  int v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + (c - '0');
  }
  return v;
}

// Python's round() on a double: halves go to even (the default FP rounding mode).
int round_half_even(double v) { return static_cast<int>(std::nearbyint(v)); }

cv::Mat resized(const cv::Mat& src, cv::Size to) {
  if (src.size() == to) return src;
  cv::Mat out;
  cv::resize(src, out, to, 0, 0, cv::INTER_LINEAR);
  return out;
}

}  // namespace

std::string size_text(cv::Size s) { return std::to_string(s.width) + "x" + std::to_string(s.height) + " (WxH)"; }

// ---------------------------------------------------------------- network size

const std::vector<int>& valid_network_heights() {
  static const std::vector<int> v = {320, 384, 448, 512};
  return v;
}
const std::vector<int>& valid_network_widths() {
  static const std::vector<int> v = {576, 640, 704, 768};
  return v;
}

NetworkSize parse_size_option(std::string_view text) {
  const std::string usage = "--size expects HxW with H in " + join(valid_network_heights()) +
                            " and W in " + join(valid_network_widths()) + ", got '" +
                            std::string(text) + "'";
  const size_t x = text.find('x');
  if (x == std::string_view::npos) throw InputError(usage);
  const auto h = parse_positive_int(text.substr(0, x));
  const auto w = parse_positive_int(text.substr(x + 1));
  if (!h || !w) throw InputError(usage);
  if (!contains(valid_network_heights(), *h) || !contains(valid_network_widths(), *w))
    throw InputError(usage);
  return {*h, *w};
}

// ---------------------------------------------------------------- geometry

FrameGeometry plan_geometry(cv::Size raw, NetworkSize target, bool kitti) {
  if (raw.width <= 0 || raw.height <= 0) throw InputError("frame has an empty size");
  FrameGeometry g;
  g.raw = raw;
  cv::Size current = raw;
  const cv::Size kitti_size(kKittiResizeWidth, target.height);
  if (kitti && current != kitti_size) g.kitti_resize = current = kitti_size;

  // CropCenter: enlarge only the axes shorter than the target, each to round(len * scale)
  // (which is the target length), then take the centre.
  const cv::Size wanted(target.width, target.height);
  if (current == wanted) {
    g.crop = cv::Rect({0, 0}, wanted);
    return g;
  }
  const double scale_h = std::max(1.0, double(target.height) / current.height);
  const double scale_w = std::max(1.0, double(target.width) / current.width);
  if (scale_h > 1 || scale_w > 1) {
    g.crop_resize = current = cv::Size(round_half_even(current.width * scale_w),
                                       round_half_even(current.height * scale_h));
  }
  // int((w - tw) / 2): truncation of a non-negative half.
  g.crop = cv::Rect((current.width - target.width) / 2, (current.height - target.height) / 2,
                    target.width, target.height);
  return g;
}

cv::Mat apply_geometry(const cv::Mat& src, const FrameGeometry& geometry) {
  if (src.size() != geometry.raw)
    throw InputError("apply_geometry: data of size " + size_text(src.size()) +
                     " given a plan for " + size_text(geometry.raw));
  cv::Mat m = src;
  if (geometry.kitti_resize) m = resized(m, *geometry.kitti_resize);
  if (geometry.crop_resize) m = resized(m, *geometry.crop_resize);
  return m(geometry.crop).clone();
}

// ---------------------------------------------------------------- network input

void bgr_to_network_planes(const cv::Mat& bgr, float* dst) {
  CV_Assert(bgr.type() == CV_8UC3);
  const size_t plane = size_t(bgr.rows) * bgr.cols;
  for (int r = 0; r < bgr.rows; ++r) {
    const auto* row = bgr.ptr<cv::Vec3b>(r);
    for (int c = 0; c < bgr.cols; ++c) {
      const size_t at = size_t(r) * bgr.cols + c;
      // float32 division, not a multiplication by 1/255: that is what ToTensor rounds.
      for (int ch = 0; ch < 3; ++ch) dst[ch * plane + at] = static_cast<float>(row[c][ch]) / 255.0f;
    }
  }
}

void hwc_to_chw(const cv::Mat& src, float* dst) {
  CV_Assert(src.depth() == CV_32F);
  const int n = src.channels();
  const size_t plane = size_t(src.rows) * src.cols;
  for (int r = 0; r < src.rows; ++r) {
    const float* row = src.ptr<float>(r);
    for (int c = 0; c < src.cols; ++c)
      for (int ch = 0; ch < n; ++ch) dst[ch * plane + size_t(r) * src.cols + c] = row[c * n + ch];
  }
}

}  // namespace dytanvo
