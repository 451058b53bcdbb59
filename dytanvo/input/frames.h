// Frames of a run (pipeline.md §3, §4): the frame list of an image folder or a video, pairing
// of consecutive frames, loading with the reference's imread semantics, the geometric
// preprocessing (KITTI ResizeData, CropCenter) and the conversion to network input planes.
#pragma once

#include <cstddef>
#include <memory>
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

// ---- frame list and loading ----

// True for names ending with ".png", ".jpg" or ".jpeg" (case-sensitive like the reference).
bool is_frame_file_name(std::string_view name);
// Regular files of `dir` with frame names, as "dir/name", sorted by byte-wise string order
// (Python's sort of the same strings). Throws InputError if dir is missing or has none.
std::vector<std::string> list_frame_files(const std::string& dir);
// cv::imread with default flags (8-bit BGR), refusing what the reference would silently
// convert: grayscale and 16-bit files. Throws InputError naming the file.
cv::Mat load_frame(const std::string& path);

struct Frame {
  std::size_t index = 0;
  std::string name;  // file path, or "video#index"
  cv::Mat bgr;       // CV_8UC3, H_raw x W_raw
};

// Sequential frames from an image folder (sorted) or a video file (cv::VideoCapture).
class FrameSource {
 public:
  static FrameSource open(const std::string& path);  // folder or video, decided by the path
  FrameSource(FrameSource&&) noexcept;
  FrameSource& operator=(FrameSource&&) noexcept;
  ~FrameSource();

  // Next frame in order; false at the end. Every frame must have the first frame's size.
  bool next(Frame& out);
  std::optional<std::size_t> frame_count() const;  // known for folders only
  const std::string& path() const;

 private:
  struct State;
  explicit FrameSource(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

struct FramePair {
  std::size_t index = 0;  // pair k = (frame k, frame k+1)
  Frame first, second;
};

// N frames give N-1 pairs; each frame is decoded once.
class FramePairs {
 public:
  explicit FramePairs(FrameSource source) : source_(std::move(source)) {}
  bool next(FramePair& out);

 private:
  FrameSource source_;
  std::optional<Frame> previous_;
  std::size_t pairs_ = 0;
};

// One data-loader item: both images and the intrinsics layer as network input planes.
struct NetworkInputs {
  std::vector<float> img1, img2;  // 3 x H x W each
  std::vector<float> intrinsic;   // 2 x H/4 x W/4
};
struct Intrinsics;  // camera.h
NetworkInputs prepare_pair(const FramePair& pair, const Intrinsics& k, NetworkSize size, bool kitti);

}  // namespace dytanvo
