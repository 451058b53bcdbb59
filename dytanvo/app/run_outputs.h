// What `dytanvo run` writes into --out: motions.txt line by line as pairs are computed (flushed,
// so a later failure keeps them), the per-pair flow and mask files, the trajectories.
#pragma once

#include <filesystem>
#include <fstream>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "dytanvo/app/frame_times.h"
#include "dytanvo/app/run_options.h"
#include "dytanvo/eval/geometry.h"
#include "dytanvo/odometry.h"
#include "dytanvo/vcn.h"

namespace dytanvo::app {

struct Outputs {
  std::filesystem::path dir;
  std::ofstream motions;
  std::optional<std::ofstream> passes;  // passes.txt (--stop-eps): the pose passes each pair used
  bool flow = false, mask = false, depth = false, vcn = false;
};

// Creates --out (and its flow/, mask/, depth/, vcn/ where asked), removes an earlier run's results from
// it (only the files this command writes), and opens motions.txt; UsageError otherwise.
Outputs open_outputs(const RunOptions& o);
// One "tx ty tz rx ry rz" line, flushed.
void write_motion_line(std::ofstream& out, const std::vector<float>& m);
// One pass count per line, flushed.
void write_passes_line(std::ofstream& out, int passes);
// flow/NNNNNN.npy and .png, and (`mask_png`) mask/NNNNNN.png of `mask`, where asked.
void save_pair_files(const Outputs& out, size_t pair, const PairResult& r, const cv::Mat& mask, int h, int w,
                     bool mask_png = true);
// depth/NNNNNN.npy and .png (h x w inverse depth).
void save_depth_files(const Outputs& out, size_t pair, const std::vector<float>& depth, int h, int w);
// vcn/NNNNNN.npz: flow (2, h/4, w/4), oor (h/4, w/4), dchange and dc_unc (h, w).
void save_vcn_file(const Outputs& out, size_t pair, const VcnEstimator::Result& r, cv::Size size);
// trajectory.txt (TartanAir, NED), trajectory_kitti.txt (3x4 camera-frame matrices) and
// trajectory_tum.txt; with `camera_frame` also trajectory_camera.txt and trajectory_camera_tum.txt.
// The TUM files' times come from `times`; UsageError (after the other files) when it has too few.
void write_trajectories(const std::filesystem::path& dir, const std::vector<Motion>& motions, const FrameTimes& times,
                        bool camera_frame);

}  // namespace dytanvo::app
