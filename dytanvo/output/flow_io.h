// Flow outputs of `--save-flow` (pipeline.md §13): `NNNNNN.npy` (float32 h x w x 2, the
// network flow x 20) and the reference's `visflow` colour image `NNNNNN.png`.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace dytanvo {

inline constexpr float kFlowNorm = 20.0f;  // network flow unit: input pixels / 20

// "000042": the six-digit zero-padded name the reference uses (str(k).zfill(6)).
std::string flow_file_stem(std::size_t index);

// The NPY v1.0 header NumPy's np.save writes for a C-order little-endian float32 array of
// `shape` (magic, version, length, dict, space padding to a multiple of 64, newline).
std::string npy_header_float32(const std::vector<int64_t>& shape);
// Writes float32 data of `shape` (C order) as an .npy file. Throws InputError on I/O failure.
void write_npy_float32(const std::string& path, const float* data, const std::vector<int64_t>& shape);

// Network flow planes (2 x h x w, CHW, network units) -> CV_32FC2 h x w in pixels (x 20).
cv::Mat flow_from_network_planes(const float* planes, int height, int width);
// flow: CV_32FC2 h x w (pixels) -> flow/NNNNNN.npy with shape h x w x 2.
void write_flow_npy(const std::string& path, const cv::Mat& flow);

// visflow(flow, maxF=500, n=8, hueMax=179, angShift=0): the uint8 HSV image before the
// colour conversion (exposed for tests) and the BGR result (cv::COLOR_HSV2BGR).
cv::Mat flow_to_hsv(const cv::Mat& flow, float max_flow = 500.0f, float n = 8.0f);
cv::Mat flow_to_bgr(const cv::Mat& flow);
void write_flow_png(const std::string& path, const cv::Mat& flow);

}  // namespace dytanvo
