// The rigidity cost maps of SegNet.forward (spec/segnet.md §6.2-§6.6): from forward_VCN's outputs
// and the MiDaS output of frame t, per pose pass (the camera geometry of that pass in a small
// host-written tensor), the segmentation head's 14 input maps on the nearest-sampled grid
// (rows floor(d H / 128), 128 x floor(128 W / H) points). Once per pair: the full-resolution flow
// and out-of-range maps and the grid's inverse depth. Per pass: the cost maps, three lower
// medians, the depth contrast and the standardised pseudo 3-D points, all on the device.
#pragma once

#include <string>

#include "dytanvo/input/frame_geometry.h"
#include "runtime/ops/rigidity_costs.h"
#include "runtime/program.h"

namespace dytanvo {

class RigidityMaps {
 public:
  // H x W: the segmentation input; the grid follows from it.
  RigidityMaps(rt::Program& program, int H, int W);
  int grid_height() const { return h_; }
  int grid_width() const { return w_; }

  struct PairInputs {
    rt::Tensor flow2;    // [1, 2, H/4, W/4] quarter-resolution pixels
    rt::Tensor oor2;     // [1, 1, H/4, W/4]
    rt::Tensor dchange;  // [1, 1, H, W]
    rt::Tensor dc_unc;   // [1, 1, H, W]
    rt::Tensor midas;    // [1, 1, 448, Wm] MiDaS output, before SegNet's clamp
  };
  // Records what every pass of a pair reads (into the current segment).
  void record_pair(const PairInputs& in);
  // Records one pass: `head_input` [1, 14, h, w] gets the maps in SegHead's order, scaled.
  void record_pass(const std::string& tag, const rt::Tensor& head_input);
  // fp32 [1, 1, 1, RigidityGeometry::kWords], written by the host before each pass runs.
  const rt::Tensor& geometry() const { return geometry_; }

 private:
  rt::Program& program_;
  int H_, W_, h_, w_;
  PairInputs in_;
  rt::Tensor disp_, flow_full_, oor_full_, geometry_;
};

// pipeline.md §8.4 on the device: `logits` [1, 1, H, W] -> cv::resize to the raw size -> sigmoid
// (`probabilities`, [1, 1, H_raw, W_raw]) -> P > threshold -> the frames' KITTI / crop resizes and
// centre crop -> x1/4 (cv::resize INTER_LINEAR throughout) into `mask` [1, 1, h, w].
void record_mask_postprocess(rt::Program& program, const std::string& tag, const rt::Tensor& logits,
                             const FrameGeometry& geometry, float threshold, const rt::Tensor& probabilities,
                             const rt::Tensor& mask);

}  // namespace dytanvo
