// The geometric preprocessing of frames (pipeline.md §4: KITTI ResizeData, CropCenter) for a
// network input size, and the conversion of frames to network input planes.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

namespace dytanvo {

// ---- network input size (`--size HxW`) ----

struct NetworkSize {
  int height = 448;  // H
  int width = 640;   // W
};
const std::vector<int>& valid_network_heights();  // 320 384 448 512
const std::vector<int>& valid_network_widths();   // 576 640 704 768
// Parses "HxW", e.g. "448x640"; throws InputError naming the valid values otherwise.
NetworkSize parse_size_option(std::string_view text);

// ---- geometry (Datasets/utils.py ResizeData, CropCenter) ----

// What the reference's transform chain does to a frame of a given raw size. Every entry of
// a sample (both images, the intrinsics layer, later the segmentation mask) gets the same
// operations because the reference decides from the first entry's size only.
struct FrameGeometry {
  cv::Size raw;                         // W_raw x H_raw as read
  std::optional<cv::Size> kitti_resize;  // ResizeData((H, 1226)), only when it changes the size
  std::optional<cv::Size> crop_resize;   // CropCenter's per-axis enlargement of short axes
  cv::Rect crop;                         // centre crop, in the (resized) frame
  cv::Size network() const { return crop.size(); }  // W x H
};

inline constexpr int kKittiResizeWidth = 1226;
FrameGeometry plan_geometry(cv::Size raw, NetworkSize target, bool kitti);
// Resizes (cv::resize INTER_LINEAR, any depth/channels) and crops; the result is contiguous.
cv::Mat apply_geometry(const cv::Mat& src, const FrameGeometry& geometry);

// ---- network input ----

// CV_8UC3 BGR (H x W) -> planes B, G, R of float32 value/255 (the reference's ToTensor),
// written to dst[0 .. 3*H*W).
void bgr_to_network_planes(const cv::Mat& bgr, float* dst);
// Any CV_32FCn matrix, HWC -> CHW into dst[0 .. n*H*W).
void hwc_to_chw(const cv::Mat& src, float* dst);

// "WxH (WxH)", for messages.
std::string size_text(cv::Size s);

}  // namespace dytanvo
