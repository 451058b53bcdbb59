#include "dytanvo/input/mask_postprocess.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "dytanvo/input/camera.h"

namespace dytanvo {

cv::Mat binary_mask_at_raw_size(const cv::Mat& logits, cv::Size raw, double threshold) {
  CV_Assert(logits.type() == CV_32F);
  cv::Mat resized;
  cv::resize(logits, resized, raw, 0, 0, cv::INTER_LINEAR);
  // NumPy 1.x compares the float32 probabilities with the threshold rounded to float32.
  const float thr = static_cast<float>(threshold);
  cv::Mat mask(raw, CV_64F);
  for (int r = 0; r < raw.height; ++r)
    for (int c = 0; c < raw.width; ++c) {
      const float probability = 1.0f / (1.0f + std::exp(-resized.at<float>(r, c)));
      mask.at<double>(r, c) = probability > thr ? 1.0 : 0.0;
    }
  return mask;
}

cv::Mat postprocess_segmentation(const cv::Mat& logits, const FrameGeometry& geometry, double threshold) {
  // Bilinear resizes of the float64 mask, as the reference (ResizeData/CropCenter on a
  // float64 array), converted to float32 only at the end.
  const cv::Mat raw_mask = binary_mask_at_raw_size(logits, geometry.raw, threshold);
  cv::Mat quarter = downscale_by_4(apply_geometry(raw_mask, geometry));
  cv::Mat out;
  quarter.convertTo(out, CV_32F);
  return out;
}

}  // namespace dytanvo
