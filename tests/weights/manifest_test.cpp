// The network manifests against the specification's headline counts and example keys.
#include "dytanvo/manifests/manifests.h"

#include <gtest/gtest.h>

#include <set>

namespace dytanvo::manifests {
namespace {

const ExpectedTensor* find(const std::vector<ExpectedTensor>& m, const std::string& name) {
  for (const auto& t : m)
    if (t.name == name) return &t;
  return nullptr;
}

std::vector<int64_t> shape_of(const std::vector<ExpectedTensor>& m, const std::string& name) {
  const ExpectedTensor* t = find(m, name);
  return t ? t->shape : std::vector<int64_t>{-1};
}

int64_t batchnorm_statistics(const std::vector<ExpectedTensor>& m, bool required_only) {
  int64_t n = 0;
  for (const auto& t : m)
    if ((t.name.ends_with(".running_mean") || t.name.ends_with(".running_var")) && (t.required || !required_only))
      n += element_count(t);
  return n;
}

TEST(Manifests, NamesAreUnique) {
  for (const auto& model : model_names()) {
    const auto m = *by_model_name(model);
    std::set<std::string> names;
    for (const auto& t : m) EXPECT_TRUE(names.insert(t.name).second) << model << ": " << t.name;
  }
  EXPECT_FALSE(by_model_name("resnet").has_value());
}

TEST(Manifests, PwcMatchesSpecCounts) {
  const auto m = pwc();
  EXPECT_EQ(m.size(), 128u);                     // matching-pwc.md §9
  EXPECT_EQ(parameter_count(m), 9'374'340);      // README headline, incl. deconv2
  EXPECT_EQ(parameter_count(m, true), 9'374'274);  // without the unused deconv2
  EXPECT_EQ(shape_of(m, "conv1a.0.weight"), (std::vector<int64_t>{16, 3, 3, 3}));
  EXPECT_EQ(shape_of(m, "conv6aa.0.bias"), (std::vector<int64_t>{196}));
  EXPECT_EQ(shape_of(m, "conv5_3.0.weight"), (std::vector<int64_t>{64, 565, 3, 3}));
  EXPECT_EQ(shape_of(m, "predict_flow4.weight"), (std::vector<int64_t>{2, 629, 3, 3}));
  EXPECT_EQ(shape_of(m, "upfeat3.weight"), (std::vector<int64_t>{597, 2, 4, 4}));
  EXPECT_EQ(shape_of(m, "dc_conv7.bias"), (std::vector<int64_t>{2}));
  EXPECT_EQ(shape_of(m, "dc_conv1.0.weight"), (std::vector<int64_t>{128, 565, 3, 3}));
  EXPECT_EQ(find(m, "upfeat2.weight"), nullptr);
  EXPECT_FALSE(find(m, "deconv2.weight")->required);
}

TEST(Manifests, PoseMatchesSpecCounts) {
  const auto m = pose();
  EXPECT_EQ(m.size(), 120u);  // pose-voflowres.md §2.2
  EXPECT_EQ(parameter_count(m), 15'135'430);
  EXPECT_EQ(shape_of(m, "firstconv.0.0.weight"), (std::vector<int64_t>{32, 5, 3, 3}));
  EXPECT_EQ(shape_of(m, "layer3.0.downsample.weight"), (std::vector<int64_t>{128, 128, 1, 1}));
  EXPECT_EQ(shape_of(m, "layer4.6.conv2.weight"), (std::vector<int64_t>{256, 256, 3, 3}));
  EXPECT_EQ(shape_of(m, "voflow_trans.0.0.weight"), (std::vector<int64_t>{128, 1536}));
  EXPECT_EQ(shape_of(m, "voflow_rot.2.bias"), (std::vector<int64_t>{3}));
  EXPECT_EQ(find(m, "layer1.1.downsample.weight"), nullptr);
}

TEST(Manifests, VonetIsBothBehindTheirPrefixes) {
  const auto m = vonet();
  EXPECT_EQ(m.size(), 248u);
  EXPECT_EQ(parameter_count(m), 9'374'340 + 15'135'430);
  EXPECT_EQ(shape_of(m, "flowNet.conv1a.0.weight"), (std::vector<int64_t>{16, 3, 3, 3}));
  EXPECT_EQ(shape_of(m, "flowPoseNet.layer4.3.conv2.bias"), (std::vector<int64_t>{256}));
  EXPECT_EQ(shape_of(m, "flowPoseNet.voflow_rot.2.weight"), (std::vector<int64_t>{3, 32}));
}

TEST(Manifests, SegnetMatchesSpecCounts) {
  // segnet.md §7.8: used 9 836 515 (sf) / 9 835 938 (kitti); plus dead proj3-6 and the saved
  // but unused modules = SegNet without MiDaS minus the det branch (19 524 982).
  const auto sf = segnet(SegnetVariant::SceneFlow);
  EXPECT_EQ(parameter_count(sf, true), 9'836'515);
  EXPECT_EQ(parameter_count(sf), 33'167'461 - 19'524'982);
  const auto kitti = segnet(SegnetVariant::Kitti);
  EXPECT_EQ(parameter_count(kitti, true), 9'835'938);
  EXPECT_EQ(parameter_count(kitti), 33'164'000 - 19'524'982);
  EXPECT_EQ(batchnorm_statistics(sf, true), 26'904);
  int64_t used_counters = 0;
  for (const auto& t : sf)
    if (t.name.ends_with(".num_batches_tracked")) {
      const auto base = t.name.substr(0, t.name.size() - std::string("num_batches_tracked").size());
      used_counters += find(sf, base + "weight")->required ? 1 : 0;
    }
  EXPECT_EQ(used_counters, 267);
  EXPECT_EQ(shape_of(sf, "f2.proj.0.conv1.weight"), (std::vector<int64_t>{12, 64, 1, 1, 1}));
  EXPECT_EQ(shape_of(sf, "dcnet.iconv2.1.weight"), (std::vector<int64_t>{2, 64, 3, 3}));
  EXPECT_EQ(shape_of(kitti, "dcnet.iconv2.1.weight"), (std::vector<int64_t>{1, 64, 3, 3}));
  EXPECT_EQ(shape_of(sf, "fgnet.proj2.weight"), (std::vector<int64_t>{7, 64, 3, 3}));
  EXPECT_TRUE(find(sf, "dc2_convo.6.weight")->required);
  EXPECT_FALSE(find(sf, "dc3_convo.6.weight")->required);
}

TEST(Manifests, MidasMatchesSpecCounts) {
  const auto m = midas();  // midas.md §4-§5
  EXPECT_EQ(m.size(), 666u);
  EXPECT_EQ(parameter_count(m), 105'362'945);
  int64_t learnable = 0, counters = 0;
  for (const auto& t : m) {
    learnable += is_batchnorm_buffer(t.name) ? 0 : 1;
    counters += t.name.ends_with("num_batches_tracked") ? 1 : 0;
  }
  EXPECT_EQ(learnable, 354);
  EXPECT_EQ(counters, 104);
  EXPECT_EQ(batchnorm_statistics(m, false), 202'880);
  EXPECT_EQ(shape_of(m, "pretrained.layer3.22.conv2.weight"), (std::vector<int64_t>{1024, 32, 3, 3}));
  EXPECT_EQ(shape_of(m, "scratch.output_conv.4.weight"), (std::vector<int64_t>{1, 32, 1, 1}));
}

}  // namespace
}  // namespace dytanvo::manifests
