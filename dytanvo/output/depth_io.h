// Depth outputs of `--save-depth`: MiDaS inverse depth as NNNNNN.npy (float32 h x w, before
// SegNet's clamp) and a colour PNG (near = bright).
#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace dytanvo {

// Inverse depth (h x w float32) -> 8-bit BGR: scaled from its finite minimum to its maximum,
// through the magma colour map (the largest inverse depth, the nearest point, brightest).
cv::Mat depth_to_bgr(const float* depth, int height, int width);
void write_depth_npy(const std::string& path, const float* depth, int height, int width);
void write_depth_png(const std::string& path, const float* depth, int height, int width);

}  // namespace dytanvo
