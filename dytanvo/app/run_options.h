// Options of `dytanvo run`, as parsed from the command line.
#pragma once

#include <optional>
#include <stdexcept>
#include <string>

namespace dytanvo::app {

struct RunOptions {
  std::string images;  // folder of frames, or a video file
  std::string size = "448x640";
  std::string intrinsics, dataset = "tartanair", kitti_calib;
  std::string flow_weights, pose_weights, vo_weights, seg_weights, midas_weights;
  int iterations = 0;  // 0: not given (2 with the segmentation weights, else 1)
  double stop_eps = 0;
  float seg_thresh = 0.7f;
  std::string init_mask = "cow";
  uint32_t seed = 0;
  std::string out;
  bool save_flow = false, save_mask = false, save_depth = false, save_vcn = false;
  std::string seg_variant;  // "sf" or "kitti"; empty: from the --seg-weights path, as the reference
  std::string gt, gt_format = "tartanair";
  std::string timestamps, timestamps_unit = "s";  // per-frame times of the TUM files; unit s, ms, us or ns
  bool camera_frame = false;  // also the trajectories in the camera frame (x right, y down, z forward)
  bool profile = false, verbose = false, quiet = false;
  bool fp16 = false;  // fp16 storage of every tensor
  std::string device;
  int max_frames = 0;  // 0: all
  // Options the user typed (a default or an empty value is not the same as no option).
  bool intrinsics_given = false, gt_format_given = false, timestamps_unit_given = false;
};

// A mistake in the options (exit code 2), as opposed to a failure while running (1).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Runs the whole sequence; returns the process exit code. Errors are printed, not thrown.
int run(const RunOptions& options);

}  // namespace dytanvo::app
