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

std::vector<float> midas_planes(const cv::Mat& bgr_raw, cv::Size segnet) {
  if (bgr_raw.type() != CV_8UC3) throw InputError("MiDaS input: expected an 8-bit 3-channel frame");
  cv::Mat resized;
  cv::resize(bgr_raw, resized, segnet, 0, 0, cv::INTER_LINEAR);
  const size_t plane = size_t(segnet.width) * segnet.height;
  std::vector<float> planes(3 * plane);
  for (int r = 0; r < resized.rows; ++r) {
    const auto* row = resized.ptr<cv::Vec3b>(r);
    for (int c = 0; c < resized.cols; ++c)
      for (int ch = 0; ch < 3; ++ch) {
        const float v = static_cast<float>(double(row[c][ch]) / 255.0);
        planes[ch * plane + size_t(r) * segnet.width + c] = (v - kMean[ch]) / kStd[ch];
      }
  }
  return planes;
}

}  // namespace dytanvo
