// Mask output of `--save-mask`. The reference saves no masks; this writes the mask the pose
// network used for a pair (flow-grid size h x w) as an 8-bit PNG: 255 where the mask is > 0
// (the pose network's "masked" test, pose-voflowres.md §1.2), else 0.
#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace dytanvo {

// CV_32F mask (h x w) -> CV_8U 0/255.
cv::Mat mask_to_png_image(const cv::Mat& mask);
// Writes mask_to_png_image(mask); throws InputError naming the file on failure.
void write_mask_png(const std::string& path, const cv::Mat& mask);
// The binary mask of the reference's float32 comparison P > float32(threshold) (pipeline.md §8.4)
// of raw-size probabilities: CV_32F 0/1.
cv::Mat binary_mask_from_probabilities(const float* probabilities, cv::Size size, float threshold);
// The frame with the mask's pixels (> 0) tinted red (half frame, half red); the others unchanged.
cv::Mat mask_overlay(const cv::Mat& bgr, const cv::Mat& mask);
void write_mask_overlay_png(const std::string& path, const cv::Mat& bgr, const cv::Mat& mask);
// Mask from 1 x 1 x h x w float planes (the segmask tensor on the host).
cv::Mat mask_from_planes(const float* plane, int height, int width);

}  // namespace dytanvo
