#include "dytanvo/depth.h"

#include "runtime/ops/resize.h"

namespace dytanvo {

DepthEstimator::DepthEstimator(rt::Context& ctx, const weights::WeightStore& store, cv::Size raw, bool fp16)
    : segnet_(segnet_input_size(raw)),
      width_(midas_input_width(segnet_)),
      program_(ctx, "depth", fp16 ? rt::Element::F16 : rt::Element::F32) {
  net_ = std::make_unique<MidasNet>(program_, store, kMidasHeight, width_);
  frame_ = program_.persistent({1, 3, segnet_.height, segnet_.width}, "midas_frame");
  depth_ = program_.persistent({1, 1, kMidasHeight, width_}, "depth");
  rt::ops::resize(program_, "midas.resize", frame_, net_->input());  // BL, align_corners False
  net_->record(depth_);
  program_.finalize();
}

std::vector<float> DepthEstimator::estimate(const cv::Mat& bgr_raw) {
  program_.write(frame_, midas_planes(bgr_raw, segnet_));
  program_.run();
  return program_.read(depth_);
}

}  // namespace dytanvo
