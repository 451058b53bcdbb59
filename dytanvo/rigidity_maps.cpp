#include "dytanvo/rigidity_maps.h"

#include <limits>

#include "dytanvo/nets/rigidmask_blocks.h"
#include "runtime/ops/depth_points.h"
#include "runtime/ops/eltwise.h"
#include "runtime/ops/lower_median.h"
#include "runtime/ops/points_standardize.h"
#include "runtime/ops/resize.h"

namespace dytanvo {
namespace {

using rt::Tensor;

constexpr double kGridRows = 128.0;  // nearest sampling at 128 / H (§6.2)
constexpr float kDispMin = 1e-6f;    // SegNet's clamp of the MiDaS output (§6.5 step 3)

// cv::resize INTER_LINEAR of a one-channel map, optionally of a window of it.
void opencv_resize(rt::Program& p, const std::string& name, const Tensor& x, const Tensor& out,
                   const cv::Rect& window = {}, double scale = 0) {
  rt::ops::ResizeOptions o;
  o.opencv = true;
  o.window_x = window.x, o.window_y = window.y, o.window_w = window.width, o.window_h = window.height;
  o.scale_h = o.scale_w = scale;
  rt::ops::resize(p, name, x, out, o);
}

Tensor map_tensor(rt::Program& p, cv::Size size, const std::string& name) {
  return p.intermediate({1, 1, size.height, size.width}, name);
}

}  // namespace

RigidityMaps::RigidityMaps(rt::Program& program, int H, int W)
    : program_(program),
      H_(H),
      W_(W),
      h_(int(rt::ops::nearest_scale_indices(H, kGridRows / H).size())),
      w_(int(rt::ops::nearest_scale_indices(W, kGridRows / H).size())) {
  geometry_ = program.persistent({1, 1, 1, rt::ops::RigidityGeometry::kWords}, "segnet.geometry");
}

void RigidityMaps::record_pair(const PairInputs& in) {
  in_ = in;
  const Tensor dispo = program_.intermediate(in.midas.shape(), "dispo");
  rt::ops::clamp(program_, "dispo.clamp", in.midas, kDispMin, std::numeric_limits<float>::infinity(), dispo);
  disp_ = program_.persistent({1, 1, h_, w_}, "disp");
  rigidmask_bilinear(program_, "disp", dispo, disp_);
  flow_full_ = program_.persistent({1, 2, H_, W_}, "flow_full");
  rigidmask_bilinear(program_, "flow_full", in.flow2, flow_full_, 4.0f);
  oor_full_ = program_.persistent({1, 1, H_, W_}, "oor_full");
  rigidmask_bilinear(program_, "oor_full", in.oor2, oor_full_);
}

void RigidityMaps::record_pass(const std::string& tag, const Tensor& head_input) {
  rt::expect_shape(tag, "head input", head_input, {1, 14, h_, w_});
  const Tensor points = program_.intermediate({1, rt::ops::kRigidityPointChannels, h_, w_}, tag + ".points");
  rt::ops::rigidity_costs(program_, tag + ".costs", {flow_full_, oor_full_, in_.dchange, in_.dc_unc, disp_},
                          kGridRows / H_, geometry_, head_input.channels(0, 7), points);
  const Tensor medians = program_.intermediate({1, 3, 1, 1}, tag + ".medians");
  rt::ops::lower_median(program_, tag + ".median_disp", points.channels(6, 1), medians.channels(0, 1));
  rt::ops::lower_median(program_, tag + ".median_p3dmag", points.channels(5, 1), medians.channels(1, 1));
  rt::ops::lower_median(program_, tag + ".median_depth", points.channels(7, 1), medians.channels(2, 1));
  const Tensor xs = program_.intermediate({1, 6, h_, w_}, tag + ".points3d");
  rt::ops::depth_points(program_, tag + ".depth_points", points, medians, geometry_, head_input.channels(7, 1), xs);
  rt::ops::points_standardize(program_, tag + ".standardize", xs, head_input.channels(8, 6));
}

void record_mask_postprocess(rt::Program& program, const std::string& tag, const Tensor& logits,
                             const FrameGeometry& g, float threshold, const Tensor& probabilities, const Tensor& mask) {
  const Tensor raw_logits = map_tensor(program, g.raw, tag + ".logits_raw");
  opencv_resize(program, tag + ".logits_raw", logits, raw_logits);
  rt::ops::eltwise(program, tag + ".sigmoid", rt::ops::EltwiseOp::Sigmoid, raw_logits, probabilities);
  Tensor binary = map_tensor(program, g.raw, tag + ".mask_raw");
  rt::ops::threshold(program, tag + ".threshold", probabilities, threshold, binary);
  for (const auto& size : {g.kitti_resize, g.crop_resize}) {
    if (!size) continue;
    const Tensor resized = map_tensor(program, *size, tag + ".mask_resized");
    opencv_resize(program, tag + ".mask_resize", binary, resized);
    binary = resized;
  }
  opencv_resize(program, tag + ".mask_quarter", binary, mask, g.crop, 0.25);
}

}  // namespace dytanvo
