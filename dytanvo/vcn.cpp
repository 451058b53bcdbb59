#include "dytanvo/vcn.h"

#include "dytanvo/input/segnet_input.h"
#include "runtime/weights/weight_store.h"

namespace dytanvo {

manifests::SegnetVariant segnet_variant_from_name(const std::filesystem::path& checkpoint) {
  return checkpoint.string().find("kitti") != std::string::npos ? manifests::SegnetVariant::Kitti
                                                                 : manifests::SegnetVariant::SceneFlow;
}

VcnEstimator::VcnEstimator(rt::Context& ctx, const weights::WeightStore& store, manifests::SegnetVariant variant,
                           cv::Size raw)
    : size_(segnet_input_size(raw)), program_(ctx, "vcn", rt::Element::F32) {
  net_ = std::make_unique<VcnNet>(program_, store, variant, size_.height, size_.width);  // checks the file first
  mean_t_ = manifests::segnet_input_mean(store, "mean_L");
  mean_t1_ = manifests::segnet_input_mean(store, "mean_R");
  out_ = net_->make_outputs();
  net_->record(out_);
  program_.finalize();
}

void VcnEstimator::run(const cv::Mat& bgr_t, const cv::Mat& bgr_t1) {
  const rt::Tensor& in = net_->input();
  program_.write(in.slice(0, 0, 1), segnet_planes(bgr_t, size_, mean_t_));
  program_.write(in.slice(0, 1, 1), segnet_planes(bgr_t1, size_, mean_t1_));
  program_.run();
}

VcnEstimator::Result VcnEstimator::read() {
  return {program_.read(out_.flow), program_.read(out_.oor), program_.read(out_.dchange), program_.read(out_.dc_unc)};
}

}  // namespace dytanvo
