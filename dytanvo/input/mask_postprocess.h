// Host-side reference of the segmentation-output post-processing (pipeline.md §8.4):
// logits at the segmentation input size -> binary mask at raw size -> the frames' geometry
// -> x1/4 -> the pose network's segmask on the flow grid.
#pragma once

#include <opencv2/core.hpp>

#include "dytanvo/input/frames.h"

namespace dytanvo {

// (The threshold schedule of §8.1 is dytanvo::threshold_schedule in odometry.h.)

// Logits (CV_32F, any size) resized to `raw` (INTER_LINEAR), sigmoid in float32, then 1.0
// where the probability exceeds float32(threshold): CV_64F raw-size 0/1 mask.
cv::Mat binary_mask_at_raw_size(const cv::Mat& logits, cv::Size raw, double threshold);

// The whole §8.4 chain: CV_32F mask, H/4 x W/4, values in [0, 1] (fractional at edges).
cv::Mat postprocess_segmentation(const cv::Mat& logits, const FrameGeometry& geometry, double threshold);

}  // namespace dytanvo
