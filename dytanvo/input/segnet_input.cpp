#include "dytanvo/input/segnet_input.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "dytanvo/input/input_error.h"

namespace dytanvo {
namespace {

// floor(v / 64) * 64, plus 64 where that is below v (v a float: 1.2 * 480 = 576.0 stays).
int ceil64(double v) {
  const int down = int(std::floor(v / 64.0)) * 64;
  return down < v ? down + 64 : down;
}

constexpr float kMean[3] = {0.485f, 0.456f, 0.406f};
constexpr float kStd[3] = {0.229f, 0.224f, 0.225f};

}  // namespace

cv::Size segnet_input_size(cv::Size raw) {
  if (raw.width <= 0 || raw.height <= 0) throw InputError("frame has an empty size");
  return {ceil64(1.2 * raw.width), ceil64(1.2 * raw.height)};
}

int midas_input_width(cv::Size segnet) {
  const double w = double(segnet.width) * kMidasHeight / double(segnet.height);
  return int(std::floor(w / 32.0) * 32.0);
}

// cv::resize of the frame to `size` (INTER_LINEAR, uint8), then plane p of pixel (b, g, r) = value(p, pixel).
template <typename Value>
std::vector<float> resized_planes(const cv::Mat& bgr_raw, cv::Size size, const char* what, Value value) {
  if (bgr_raw.type() != CV_8UC3) throw InputError(std::string(what) + ": expected an 8-bit 3-channel frame");
  cv::Mat resized;
  cv::resize(bgr_raw, resized, size, 0, 0, cv::INTER_LINEAR);
  const size_t plane = size_t(size.width) * size.height;
  std::vector<float> planes(3 * plane);
  for (int r = 0; r < resized.rows; ++r) {
    const auto* row = resized.ptr<cv::Vec3b>(r);
    for (int c = 0; c < resized.cols; ++c)
      for (int p = 0; p < 3; ++p) planes[p * plane + size_t(r) * size.width + c] = value(p, row[c]);
  }
  return planes;
}

std::vector<float> midas_planes(const cv::Mat& bgr_raw, cv::Size segnet) {
  return resized_planes(bgr_raw, segnet, "MiDaS input", [](int p, const cv::Vec3b& bgr) {
    const float v = static_cast<float>(double(bgr[p]) / 255.0);
    return (v - kMean[p]) / kStd[p];
  });
}

std::vector<float> segnet_planes(const cv::Mat& bgr_raw, cv::Size segnet, const std::array<double, 3>& mean) {
  // plane p (R, G, B) from BGR channel 2 - p
  return resized_planes(bgr_raw, segnet, "segmentation input", [&](int p, const cv::Vec3b& bgr) {
    return static_cast<float>(double(bgr[2 - p]) / 255.0 - mean[p]);
  });
}

}  // namespace dytanvo
