// Camera intrinsics of a run: dataset presets, `--intrinsics fx,fy,cx,cy`, KITTI calib.txt
// (pipeline.md §2) and the intrinsics layer fed to the pose network (pose-voflowres.md §1.3).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "dytanvo/dytanvo.h"
#include "dytanvo/input/frame_geometry.h"

namespace dytanvo {


// Intrinsics (fx, fy, cx, cy, optional stereo baseline) is the public API's type.

// Preset names accepted on the command line, in the reference's precedence order.
const std::vector<std::string>& dataset_preset_names();  // kitti airdos tartanair ...

// Values of `dataset_intrinsics(name, is_15mm)`. Throws InputError for an unknown name.
Intrinsics dataset_intrinsics(std::string_view preset, bool is_15mm = false);

// The reference switches SceneFlow to its 15 mm lens when "15mm" occurs anywhere in the
// frame folder path.
bool path_says_15mm(std::string_view frames_path);

// Parses "fx,fy,cx,cy" (four finite numbers, fx and fy > 0). The baseline is left unset.
Intrinsics parse_intrinsics_option(std::string_view text);

// KITTI calib.txt: fx, fy, cx, cy from P2 and baseline P2[0,3]/P2[0,0] - P3[0,3]/P3[0,0].
Intrinsics read_kitti_calibration(const std::string& path);
Intrinsics parse_kitti_calibration(std::string_view contents, const std::string& source_name);

// The layer at raw resolution: CV_32FC2, H_raw x W_raw, (u - cx + 0.5)/fx and
// (v - cy + 0.5)/fy in float32 with float32-rounded intrinsics.
cv::Mat make_intrinsics_layer(int raw_width, int raw_height, const Intrinsics& k);

// The layer as the network sees it: raw layer -> the frames' resize/crop -> x1/4 bilinear
// (CV_32FC2, H/4 x W/4). `geometry` is the plan computed for the raw frame size.
cv::Mat network_intrinsics_layer(const Intrinsics& k, const FrameGeometry& geometry);

// cv::resize(..., (0,0), fx=1/4, fy=1/4, INTER_LINEAR): the reference's DownscaleFlow.
cv::Mat downscale_by_4(const cv::Mat& src);

}  // namespace dytanvo
