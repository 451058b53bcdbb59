#include "dytanvo/output/mask_io.h"

#include <opencv2/imgcodecs.hpp>

#include "dytanvo/input/input_error.h"

namespace dytanvo {

cv::Mat mask_to_png_image(const cv::Mat& mask) {
  CV_Assert(mask.type() == CV_32F);
  cv::Mat out(mask.size(), CV_8U);
  for (int r = 0; r < mask.rows; ++r)
    for (int c = 0; c < mask.cols; ++c) out.at<uint8_t>(r, c) = mask.at<float>(r, c) > 0.f ? 255 : 0;
  return out;
}

namespace {

void write_png(const std::string& path, const cv::Mat& image) {
  try {
    if (cv::imwrite(path, image)) return;
  } catch (const cv::Exception& e) {
    throw InputError("cannot write mask '" + path + "': " + e.what());
  }
  throw InputError("cannot write mask '" + path + "'");
}

}  // namespace

void write_mask_png(const std::string& path, const cv::Mat& mask) { write_png(path, mask_to_png_image(mask)); }

cv::Mat binary_mask_from_probabilities(const float* probabilities, cv::Size size, float threshold) {
  cv::Mat mask(size, CV_32F);
  for (int r = 0; r < size.height; ++r)
    for (int c = 0; c < size.width; ++c)
      mask.at<float>(r, c) = probabilities[size_t(r) * size.width + c] > threshold ? 1.0f : 0.0f;
  return mask;
}

cv::Mat mask_overlay(const cv::Mat& bgr, const cv::Mat& mask) {
  CV_Assert(bgr.type() == CV_8UC3 && mask.type() == CV_32F && bgr.size() == mask.size());
  cv::Mat out = bgr.clone();
  for (int r = 0; r < out.rows; ++r)
    for (int c = 0; c < out.cols; ++c) {
      if (!(mask.at<float>(r, c) > 0.f)) continue;
      cv::Vec3b& p = out.at<cv::Vec3b>(r, c);
      p = cv::Vec3b(uint8_t(p[0] / 2), uint8_t(p[1] / 2), uint8_t(p[2] / 2 + 128));
    }
  return out;
}

void write_mask_overlay_png(const std::string& path, const cv::Mat& bgr, const cv::Mat& mask) {
  write_png(path, mask_overlay(bgr, mask));
}

cv::Mat mask_from_planes(const float* plane, int height, int width) {
  return cv::Mat(height, width, CV_32F, const_cast<float*>(plane)).clone();
}

}  // namespace dytanvo
