// The segmentation network's view of a raw frame (spec/segnet.md §1.2, §1.4, §6.5): its input
// size, and the normalised frame MiDaS reads.
#pragma once

#include <array>
#include <vector>

#include <opencv2/core.hpp>

namespace dytanvo {

// H_seg x W_seg = ceil64(1.2 H_raw) x ceil64(1.2 W_raw), from the raw (uncropped) frame.
cv::Size segnet_input_size(cv::Size raw);
// MiDaS reads 448 x Wm, Wm = trunc((W_seg 448 / H_seg) // 32 * 32).
inline constexpr int kMidasHeight = 448;
int midas_input_width(cv::Size segnet);
// Frame t as MiDaS gets it before its resize: cv::resize to the SegNet size (INTER_LINEAR, uint8),
// / 255 in float64 rounded to float32, then (v - mean) / std per channel index in float32 with
// the ImageNet constants, the channels kept in B, G, R order (quirk 15): 3 planes of H_seg x W_seg.
std::vector<float> midas_planes(const cv::Mat& bgr_raw, cv::Size segnet);
// Frame t or t + 1 as SegNet itself reads it (§1.4): cv::resize to the SegNet size (INTER_LINEAR,
// uint8), the channels reversed to R, G, B, v / 255 - mean[c] in float64 (`mean` in R, G, B
// order: the checkpoint's mean_L for frame t, mean_R for t + 1) rounded to float32: 3 planes.
std::vector<float> segnet_planes(const cv::Mat& bgr_raw, cv::Size segnet, const std::array<double, 3>& mean);

}  // namespace dytanvo
