// Frames of a run (pipeline.md §3, §4): the frame list of an image folder or a video, pairing
// of consecutive frames, loading with the reference's imread semantics. Their geometry and
// conversion to network planes: frame_geometry.h; a pair as network inputs: network_inputs.h.
#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "dytanvo/input/frame_geometry.h"

namespace dytanvo {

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
  // A video's frame rate as its container states it (CAP_PROP_FPS); none for a folder, or a video
  // that states none.
  std::optional<double> frames_per_second() const;
  // A folder's files skipped only for the case of their extension (a.PNG, b.Jpg): the reference's
  // loaders skip them too, so they are left out, but the user should hear of it.
  const std::vector<std::string>& case_skipped() const;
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

}  // namespace dytanvo
