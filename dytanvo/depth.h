// MiDaS inverse depth of a raw frame as the segmentation network computes it (spec/segnet.md
// §6.5): the normalised frame at the SegNet size goes to the device, which resizes it to
// 448 x Wm and runs MiDaS. One program, recorded once, replayed per frame.
#pragma once

#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "dytanvo/input/segnet_input.h"
#include "dytanvo/nets/midas_net.h"
#include "runtime/context.h"
#include "runtime/program.h"

namespace dytanvo {

class DepthEstimator {
 public:
  // Frames of `raw` size; `store` holds the MiDaS weights (checked against its manifest).
  DepthEstimator(rt::Context& ctx, const weights::WeightStore& store, cv::Size raw, bool fp16 = false);

  int height() const { return kMidasHeight; }
  int width() const { return width_; }
  // Inverse depth of a raw BGR frame, height() x width() row-major, before SegNet's clamp.
  std::vector<float> estimate(const cv::Mat& bgr_raw);
  double macs() const { return net_->macs(); }
  uint64_t weight_bytes() const { return program_.constant_bytes(); }
  uint64_t arena_bytes() const { return program_.arena_bytes(); }

 private:
  cv::Size segnet_;
  int width_;
  rt::Program program_;
  std::unique_ptr<MidasNet> net_;
  rt::Tensor frame_, depth_;
};

}  // namespace dytanvo
