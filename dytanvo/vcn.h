// SegNet's forward_VCN on a raw frame pair (spec/segnet.md §1.4, §2-§5): both frames, prepared as
// SegNet takes them with the checkpoint's input means, go to the device, which computes the second
// flow, its out-of-range logit and the depth change. One program, recorded once, replayed per
// pair; the outputs stay on the device (read back only when asked for).
#pragma once

#include <array>
#include <filesystem>
#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "dytanvo/nets/vcn_net.h"
#include "runtime/context.h"
#include "runtime/program.h"

namespace dytanvo {

// The reference's choice (§1.1, quirk 16): the KITTI variant where the checkpoint's path, as given,
// contains "kitti".
manifests::SegnetVariant segnet_variant_from_name(const std::filesystem::path& checkpoint);

// Always fp32 storage, whatever --fp16 says for the other networks: rounding the 4-D cost volumes
// to fp16 moves the soft-argmax windows wherever the two best scores are within fp16 rounding
// (with random weights: a mean flow error of 0.52 px, 23 % of values within 0.1 px).
class VcnEstimator {
 public:
  VcnEstimator(rt::Context& ctx, const weights::WeightStore& store, manifests::SegnetVariant variant, cv::Size raw);

  // On the host: flow (2, h/4, w/4), quarter-resolution pixels; oor (h/4, w/4); dchange and
  // dc_unc (h, w); h x w = size().
  struct Result {
    std::vector<float> flow, oor, dchange, dc_unc;
  };
  void run(const cv::Mat& bgr_t, const cv::Mat& bgr_t1);
  Result read();

  cv::Size size() const { return size_; }
  double macs() const { return net_->macs(); }
  uint64_t weight_bytes() const { return program_.constant_bytes(); }
  uint64_t arena_bytes() const { return program_.arena_bytes(); }

 private:
  cv::Size size_;
  std::array<double, 3> mean_t_, mean_t1_;
  rt::Program program_;
  std::unique_ptr<VcnNet> net_;
  VcnNet::Outputs out_;
};

}  // namespace dytanvo
