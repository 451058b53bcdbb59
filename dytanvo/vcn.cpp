#include "dytanvo/vcn.h"

#include "dytanvo/input/segnet_input.h"
#include "runtime/weights/weight_store.h"

namespace dytanvo {

manifests::SegnetVariant segnet_variant_from_name(const std::filesystem::path& checkpoint) {
  return checkpoint.string().find("kitti") != std::string::npos ? manifests::SegnetVariant::Kitti
                                                                 : manifests::SegnetVariant::SceneFlow;
}

std::array<double, 3> segnet_input_mean(const weights::WeightStore& store, const std::string& name) {
  std::vector<std::span<const float>> rows;
  if (const auto* whole = store.find(name)) {
    if (whole->data.size() % 3 != 0 || whole->data.empty())
      throw weights::WeightError(store.source_name() + ": '" + name + "' " + weights::shape_to_string(whole->shape) +
                                 " is not a list of RGB rows");
    for (size_t i = 0; i < whole->data.size(); i += 3) rows.push_back(whole->data.subspan(i, 3));
  }
  for (size_t i = 0; const auto* row = store.find(name + "." + std::to_string(i)); ++i) {
    if (row->data.size() != 3)
      throw weights::WeightError(store.source_name() + ": '" + row->name + "' " + weights::shape_to_string(row->shape) +
                                 " is not an RGB row");
    rows.push_back(row->data);
  }
  if (rows.empty())
    throw weights::WeightError(store.source_name() + ": no '" + name +
                               "' (the segmentation network's input means); is this a SegNet checkpoint?");
  std::array<double, 3> mean{};
  for (const auto& r : rows)
    for (int c = 0; c < 3; ++c) mean[c] += double(r[c]);
  for (double& m : mean) m /= double(rows.size());
  return mean;
}

VcnEstimator::VcnEstimator(rt::Context& ctx, const weights::WeightStore& store, manifests::SegnetVariant variant,
                           cv::Size raw)
    : size_(segnet_input_size(raw)), program_(ctx, "vcn", rt::Element::F32) {
  net_ = std::make_unique<VcnNet>(program_, store, variant, size_.height, size_.width);  // checks the file first
  mean_t_ = segnet_input_mean(store, "mean_L");
  mean_t1_ = segnet_input_mean(store, "mean_R");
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
