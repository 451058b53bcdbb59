#include "dytanvo/segnet_stage.h"

#include "dytanvo/input/segnet_input.h"
#include "runtime/ops/resize.h"

namespace dytanvo {

using rt::Tensor;

SegNetStage::SegNetStage(const weights::WeightStore& segnet, const weights::WeightStore& midas, const Config& config)
    : segnet_store_(segnet),
      midas_store_(midas),
      config_(config),
      segnet_(segnet_input_size(config.geometry.raw)),
      midas_width_(midas_input_width(segnet_)),
      camera_(segnet_camera(config.intrinsics, config.geometry.raw, segnet_)),
      mean_t_(manifests::segnet_input_mean(segnet, "mean_L")),
      mean_t1_(manifests::segnet_input_mean(segnet, "mean_R")) {}

void SegNetStage::record_pair(rt::Program& program) {
  if (program.storage() != rt::Element::F32)
    throw rt::RuntimeError("the segmentation network runs in fp32 only (its cost volumes and cost maps lose the "
                           "mask in fp16): run without --fp16");
  program_ = &program;
  const int H = segnet_.height, W = segnet_.width;
  vcn_ = std::make_unique<VcnNet>(program, segnet_store_, config_.variant, H, W);
  vcn_out_ = vcn_->make_outputs("vcn");
  vcn_->record(vcn_out_);

  midas_ = std::make_unique<MidasNet>(program, midas_store_, kMidasHeight, midas_width_);
  midas_frame_ = program.persistent({1, 3, H, W}, "midas_frame");
  depth_ = program.persistent({1, 1, kMidasHeight, midas_width_}, "depth");
  rt::ops::resize(program, "midas.resize", midas_frame_, midas_->input());
  midas_->record(depth_);

  maps_ = std::make_unique<RigidityMaps>(program, H, W);
  maps_->record_pair({vcn_out_.flow, vcn_out_.oor, vcn_out_.dchange, vcn_out_.dc_unc, depth_});
  head_ = std::make_unique<SegHead>(program, segnet_store_, maps_->grid_height(), maps_->grid_width(), H, W);
}

void SegNetStage::record(rt::Program& program, int pass, float threshold, const rt::Tensor& mask_out) {
  const std::string tag = "seg" + std::to_string(pass + 1);
  maps_->record_pass(tag, head_->input());
  const Tensor logits = program.intermediate({1, 1, segnet_.height, segnet_.width}, tag + ".logits");
  head_->record(logits);
  ++passes_;
  if (int(probabilities_.size()) <= pass) probabilities_.resize(pass + 1);
  const cv::Size raw = config_.geometry.raw;
  probabilities_[pass] = program.persistent({1, 1, raw.height, raw.width}, tag + ".probabilities");
  record_mask_postprocess(program, tag, logits, config_.geometry, threshold, probabilities_[pass], mask_out);
}

void SegNetStage::set_motion(rt::Program& program, int /*pass*/, std::span<const float> motion) {
  if (motion.size() != 6) throw rt::RuntimeError("SegNetStage::set_motion: expected 6 numbers");
  std::array<float, 6> m{};
  std::copy(motion.begin(), motion.end(), m.begin());
  program.write(maps_->geometry(), rigidity_geometry(camera_, m).pack());
}

void SegNetStage::set_frames(const cv::Mat& bgr_t, const cv::Mat& bgr_t1) {
  const Tensor& in = vcn_->input();
  program_->write(in.slice(0, 0, 1), segnet_planes(bgr_t, segnet_, mean_t_));
  program_->write(in.slice(0, 1, 1), segnet_planes(bgr_t1, segnet_, mean_t1_));
  program_->write(midas_frame_, midas_planes(bgr_t, segnet_));
}

std::vector<float> SegNetStage::probabilities(int pass) const { return program_->read(probabilities_.at(pass)); }

VcnEstimator::Result SegNetStage::vcn_result() const {
  return {program_->read(vcn_out_.flow), program_->read(vcn_out_.oor), program_->read(vcn_out_.dchange),
          program_->read(vcn_out_.dc_unc)};
}

std::vector<float> SegNetStage::depth() const { return program_->read(depth_); }

}  // namespace dytanvo
