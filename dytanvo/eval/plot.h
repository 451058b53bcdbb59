// Trajectory plot written next to the pose file (spec/pipeline.md §13), drawn with OpenCV:
// top view x (right) against y (up) like the reference's matplotlib figure, ground truth
// dashed black, estimate solid orange, title "ATE <value>", legend. Equal axis scales, so the
// picture is not distorted (the reference lets matplotlib stretch each axis).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "dytanvo/eval/geometry.h"

namespace dytanvo {

struct PlotOptions {
  int width = 800;
  int height = 800;
  std::string title;  // e.g. "ATE 0.1234"
  std::string gt_label = "Ground Truth";
  std::string est_label = "DytanVO";
};

// Either trajectory may be empty (then it is neither drawn nor listed in the legend).
cv::Mat plot_trajectories(const std::vector<PoseQuat>& gt, const std::vector<PoseQuat>& est, const PlotOptions& options = {});
void write_trajectory_plot(const std::filesystem::path& file, const std::vector<PoseQuat>& gt,
                         const std::vector<PoseQuat>& est, const PlotOptions& options = {});
// The reference's title text: "ATE %.4f".
std::string ate_title(double ate);

// Tick positions at 1, 2 or 5 times a power of ten covering [lo, hi], about `target` of them.
std::vector<double> nice_ticks(double lo, double hi, int target = 6);

}  // namespace dytanvo
