// What the `dytanvo` command reaches beside the public API (include/dytanvo/dytanvo.h): the
// device programs of a Tracker for --profile, --verbose and --save-vcn. Not installed.
#pragma once

#include <opencv2/core.hpp>

#include "dytanvo/depth.h"
#include "dytanvo/dytanvo.h"
#include "dytanvo/vulkan.h"
#include "dytanvo/input/camera.h"
#include "dytanvo/input/frame_geometry.h"
#include "dytanvo/odometry.h"
#include "dytanvo/segnet_stage.h"
#include "runtime/context.h"
#include "runtime/weights/weight_store.h"

namespace dytanvo {

// The configuration checks that do not need a frame, in the command's words; returns the pose
// passes per pair. Throws Error(Configuration).
int resolve_iterations(const Config& config);
// The segmentation checkpoint's variant: Config::seg_variant, else from the seg_weights path as
// the reference decides. Throws Error(Configuration) for another name.
manifests::SegnetVariant resolve_segnet_variant(const Config& config);
// The camera must fit the frame in the precision the networks use: focal lengths finite and
// positive as floats, the principal point inside the raw frame. Throws Error(Configuration).
void check_intrinsics_fit(const Intrinsics& k, cv::Size raw);

// A checkpoint named by `option`: a folder is refused as such (Configuration), and every error
// names the option.
weights::WeightStore open_checkpoint(const char* option, const std::string& path);

struct TrackerInternals {
  // The programs are planned for frames of `raw` size (a no-op when they already are).
  static void plan(Tracker& t, cv::Size raw);
  static rt::Context& context(Tracker& t);
  static Odometry& odometry(Tracker& t);         // after plan()
  static SegNetStage* segmentation(Tracker& t);  // null without the loop
  static const DepthEstimator* depth(Tracker& t);  // MiDaS alone (want_depth at one pass), else null
  static const weights::WeightStore* seg_weights(Tracker& t);  // null when not given
  static const FrameGeometry& geometry(Tracker& t);
  static const PairResult& last_pair(Tracker& t);
  static const std::vector<float>& thresholds(Tracker& t);
  static DeviceArray device_array(Tracker& t, bool flow);  // device_flow / device_mask
};

}  // namespace dytanvo
