// The motion segmentation network between pose passes (spec/segnet.md §6, pipeline.md §8), recorded
// into the odometry program: once per pair forward_VCN on both frames and MiDaS on frame t; per
// segmentation pass the rigidity cost maps, the depth contrast and pseudo 3-D points, the head,
// and the mask post-processing (logits -> raw size -> sigmoid -> P > threshold -> the frames'
// geometry -> x1/4) into the mask of the next pose pass. Everything stays on the device; per pass
// the host turns the pose into the camera geometry (64 numbers, segnet_geometry.h).
#pragma once

#include <memory>
#include <span>
#include <vector>

#include <opencv2/core.hpp>

#include "dytanvo/input/camera.h"
#include "dytanvo/input/frame_geometry.h"
#include "dytanvo/manifests/manifests.h"
#include "dytanvo/nets/midas_net.h"
#include "dytanvo/nets/seg_head.h"
#include "dytanvo/nets/vcn_net.h"
#include "dytanvo/odometry.h"
#include "dytanvo/rigidity_maps.h"
#include "dytanvo/segnet_geometry.h"
#include "dytanvo/vcn.h"

namespace dytanvo {

class SegNetStage : public SegmentationStage {
 public:
  struct Config {
    FrameGeometry geometry;  // of the raw frames (its raw size sets the segmentation size)
    Intrinsics intrinsics;   // of the raw frames
    manifests::SegnetVariant variant = manifests::SegnetVariant::SceneFlow;
  };
  // The stores must outlive the stage (the weights are read when the odometry records).
  SegNetStage(const weights::WeightStore& segnet, const weights::WeightStore& midas, const Config& config);

  void record_pair(rt::Program& program) override;
  void record(rt::Program& program, int pass, float threshold, const rt::Tensor& mask_out) override;
  void set_motion(rt::Program& program, int pass, std::span<const float> motion) override;

  // The raw frames t and t + 1 of the next pair (before Odometry::step).
  void set_frames(const cv::Mat& bgr_t, const cv::Mat& bgr_t1);
  // After a step: the sigmoid probabilities of segmentation pass `pass` (0-based) at the raw size,
  // row-major (the reference's fg_probs).
  std::vector<float> probabilities(int pass) const;
  cv::Size segnet_size() const { return segnet_; }
  // forward_VCN's outputs and MiDaS's, as --save-vcn and --save-depth write them.
  VcnEstimator::Result vcn_result() const;
  std::vector<float> depth() const;
  int depth_width() const { return midas_width_; }

  double vcn_macs() const { return vcn_ ? vcn_->macs() : 0; }
  double midas_macs() const { return midas_ ? midas_->macs() : 0; }
  double head_macs() const { return passes_ ? head_->macs() / passes_ : 0; }  // per segmentation pass

 private:
  const weights::WeightStore& segnet_store_;
  const weights::WeightStore& midas_store_;
  Config config_;
  cv::Size segnet_;
  int midas_width_;
  SegnetCamera camera_;
  std::array<double, 3> mean_t_, mean_t1_;
  rt::Program* program_ = nullptr;
  std::unique_ptr<VcnNet> vcn_;
  std::unique_ptr<MidasNet> midas_;
  std::unique_ptr<RigidityMaps> maps_;
  std::unique_ptr<SegHead> head_;
  VcnNet::Outputs vcn_out_;
  rt::Tensor midas_frame_, depth_;
  std::vector<rt::Tensor> probabilities_;  // per segmentation pass, raw size
  int passes_ = 0;                         // segmentation passes recorded
};

}  // namespace dytanvo
