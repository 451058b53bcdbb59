#include "dytanvo/output/depth_io.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "dytanvo/input/input_error.h"
#include "dytanvo/output/flow_io.h"

namespace dytanvo {

cv::Mat depth_to_bgr(const float* depth, int height, int width) {
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  const size_t n = size_t(height) * width;
  for (size_t i = 0; i < n; ++i)
    if (std::isfinite(depth[i])) lo = std::min(lo, depth[i]), hi = std::max(hi, depth[i]);
  cv::Mat gray(height, width, CV_8U);
  const float range = hi > lo ? hi - lo : 1.0f;
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) {
      const float v = depth[size_t(r) * width + c];
      gray.at<uint8_t>(r, c) = std::isfinite(v) ? uint8_t(std::lround(255.0f * (v - lo) / range)) : 0;
    }
  cv::Mat bgr;
  cv::applyColorMap(gray, bgr, cv::COLORMAP_MAGMA);
  return bgr;
}

void write_depth_npy(const std::string& path, const float* depth, int height, int width) {
  write_npy_float32(path, depth, {height, width});
}

void write_depth_png(const std::string& path, const float* depth, int height, int width) {
  if (!cv::imwrite(path, depth_to_bgr(depth, height, width))) throw InputError("cannot write '" + path + "'");
}

}  // namespace dytanvo
