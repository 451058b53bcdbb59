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

void write_mask_png(const std::string& path, const cv::Mat& mask) {
  try {
    if (cv::imwrite(path, mask_to_png_image(mask))) return;
  } catch (const cv::Exception& e) {
    throw InputError("cannot write mask '" + path + "': " + e.what());
  }
  throw InputError("cannot write mask '" + path + "'");
}

cv::Mat mask_from_planes(const float* plane, int height, int width) {
  return cv::Mat(height, width, CV_32F, const_cast<float*>(plane)).clone();
}

}  // namespace dytanvo
