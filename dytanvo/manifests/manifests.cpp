#include "dytanvo/manifests/manifests.h"

#include <array>
#include <utility>

namespace dytanvo::manifests {
namespace {

using Shape = std::vector<int64_t>;

// Appends state-dict entries with the PyTorch naming of each module kind.
class Builder {
 public:
  std::vector<ExpectedTensor> take() { return std::move(out_); }

  void tensor(const std::string& name, Shape shape) { out_.push_back({name, std::move(shape), required_}); }

  // Conv2d (weight [out, in, k, k]) with or without bias.
  void conv(const std::string& p, int64_t out, int64_t in, int64_t k, bool bias = true) {
    tensor(p + ".weight", {out, in, k, k});
    if (bias) tensor(p + ".bias", {out});
  }
  // ConvTranspose2d: weight [in, out, k, k].
  void deconv(const std::string& p, int64_t in, int64_t out, int64_t k) {
    tensor(p + ".weight", {in, out, k, k});
    tensor(p + ".bias", {out});
  }
  void linear(const std::string& p, int64_t out, int64_t in) {
    tensor(p + ".weight", {out, in});
    tensor(p + ".bias", {out});
  }
  // BatchNorm{2,3}d: affine parameters, running statistics, and the unused batch counter.
  void batchnorm(const std::string& p, int64_t c) {
    for (const char* n : {".weight", ".bias", ".running_mean", ".running_var"}) tensor(p + n, {c});
    const bool saved = required_;
    required_ = false;
    tensor(p + ".num_batches_tracked", {});
    required_ = saved;
  }

  // Entries added inside `fn` are present in files but not read by the network.
  template <typename Fn>
  void unused(Fn fn) {
    const bool saved = required_;
    required_ = false;
    fn();
    required_ = saved;
  }

 private:
  std::vector<ExpectedTensor> out_;
  bool required_ = true;
};

// ---- PWC-DC (matching-pwc.md) -----------------------------------------------------------

constexpr std::array<int64_t, 7> kPyramidChannels{3, 16, 32, 64, 96, 128, 196};  // input, then levels 1..6
constexpr std::array<int64_t, 5> kDenseGrowth{128, 128, 96, 64, 32};
constexpr int64_t kCorrChannels = 81;  // (2*4+1)^2 displacements
constexpr int64_t kDenseTotal = 448;   // sum of kDenseGrowth

void pwc_pyramid(Builder& b) {
  for (int l = 1; l <= 6; ++l) {
    const int64_t in = kPyramidChannels[l - 1], c = kPyramidChannels[l];
    const std::string n = "conv" + std::to_string(l);
    // Level 6 names its stride-2 conv "conv6aa" and runs it first (§3 naming quirk).
    const std::array<std::string, 3> names =
        l == 6 ? std::array<std::string, 3>{n + "aa", n + "a", n + "b"} : std::array<std::string, 3>{n + "a", n + "aa", n + "b"};
    b.conv(names[0] + ".0", c, in, 3);
    b.conv(names[1] + ".0", c, c, 3);
    b.conv(names[2] + ".0", c, c, 3);
  }
}

// Channels of the level input x_l: corr (81), then for l < 6 c1l, up-flow (2), up-feat (2).
int64_t pwc_level_input(int l) { return l == 6 ? kCorrChannels : kCorrChannels + kPyramidChannels[l] + 4; }

void pwc_decoder(Builder& b) {
  for (int l = 6; l >= 2; --l) {
    const std::string n = std::to_string(l);
    int64_t in = pwc_level_input(l);
    for (size_t k = 0; k < kDenseGrowth.size(); ++k) {
      b.conv("conv" + n + "_" + std::to_string(k) + ".0", kDenseGrowth[k], in, 3);
      in += kDenseGrowth[k];  // dense block: every output is concatenated onto the input
    }
    const int64_t dense = pwc_level_input(l) + kDenseTotal;
    b.conv("predict_flow" + n, 2, dense, 3);
    if (l > 2) {
      b.deconv("deconv" + n, 2, 2, 4);
      b.deconv("upfeat" + n, dense, 2, 4);
    } else {
      b.unused([&] { b.deconv("deconv2", 2, 2, 4); });  // in every checkpoint, never called
    }
  }
}

void pwc_context(Builder& b) {
  const std::array<std::pair<int64_t, int64_t>, 6> layers{{{565, 128}, {128, 128}, {128, 128}, {128, 96}, {96, 64}, {64, 32}}};
  for (size_t i = 0; i < layers.size(); ++i) b.conv("dc_conv" + std::to_string(i + 1) + ".0", layers[i].second, layers[i].first, 3);
  b.conv("dc_conv7", 2, 32, 3);
}

// ---- VOFlowRes (pose-voflowres.md) ------------------------------------------------------

struct ResStage {
  int blocks;
  int64_t planes;
};
constexpr std::array<ResStage, 5> kPoseStages{{{3, 64}, {4, 128}, {6, 128}, {7, 256}, {3, 256}}};
constexpr int64_t kPoseInputChannels = 5;
constexpr int64_t kPoseFlatten = 256 * 2 * 3;

void pose_body(Builder& b) {
  b.conv("firstconv.0.0", 32, kPoseInputChannels, 3);
  b.conv("firstconv.1.0", 32, 32, 3);
  b.conv("firstconv.2.0", 32, 32, 3);
  int64_t inplanes = 32;
  for (size_t s = 0; s < kPoseStages.size(); ++s) {
    const auto [blocks, planes] = kPoseStages[s];
    for (int i = 0; i < blocks; ++i) {
      const std::string p = "layer" + std::to_string(s + 1) + "." + std::to_string(i);
      b.conv(p + ".conv1.0", planes, i == 0 ? inplanes : planes, 3);
      b.conv(p + ".conv2", planes, planes, 3);
      if (i == 0) b.conv(p + ".downsample", planes, inplanes, 1);  // stride-2 shortcut of block 0
    }
    inplanes = planes;
  }
  for (const std::string head : {"voflow_trans", "voflow_rot"}) {
    b.linear(head + ".0.0", 128, kPoseFlatten);
    b.linear(head + ".1.0", 32, 128);
    b.linear(head + ".2", 3, 32);
  }
}

std::vector<ExpectedTensor> with_prefix(const std::string& prefix, std::vector<ExpectedTensor> m) {
  for (auto& t : m) t.name = prefix + t.name;
  return m;
}

// ---- SegNet (segnet.md §7) --------------------------------------------------------------

// CBR: conv (no bias) + BN; CB likewise (no ReLU, same keys under cb_unit).
void cbr(Builder& b, const std::string& p, int64_t out, int64_t in, int64_t k, const char* unit = "cbr_unit") {
  b.conv(p + "." + unit + ".0", out, in, k, false);
  b.batchnorm(p + "." + unit + ".1", out);
}
void residual_block(Builder& b, const std::string& p, int64_t out, int64_t in, int stride) {
  cbr(b, p + ".convbnrelu1", out, in, 3);
  cbr(b, p + ".convbn2", out, out, 3, "cb_unit");
  if (stride != 1 || in != out) {
    b.conv(p + ".downsample.0", out, in, 1, false);
    b.batchnorm(p + ".downsample.1", out);
  }
}
void pyramid_pooling(Builder& b, const std::string& p) {
  for (int i = 0; i < 3; ++i) cbr(b, p + ".path_module_list." + std::to_string(i), 128, 128, 1);
}
// VC: conv with bias, then BN.
void conv_bn(Builder& b, const std::string& p, int64_t out, int64_t in) {
  b.conv(p + ".0", out, in, 3);
  b.batchnorm(p + ".1", out);
}

void pspnet(Builder& b) {
  const std::string p = "pspnet.";
  cbr(b, p + "convbnrelu1_1", 16, 3, 3);
  cbr(b, p + "convbnrelu1_2", 16, 16, 3);
  cbr(b, p + "convbnrelu1_3", 32, 16, 3);
  residual_block(b, p + "res_block3.0", 64, 32, 2);
  residual_block(b, p + "res_block5.0", 128, 64, 2);
  residual_block(b, p + "res_block6.0", 128, 128, 2);
  residual_block(b, p + "res_block7.0", 128, 128, 2);
  pyramid_pooling(b, p + "pyramid_pooling");
  cbr(b, p + "upconv6.1", 64, 128, 3);
  cbr(b, p + "iconv5", 128, 192, 3);
  cbr(b, p + "upconv5.1", 64, 128, 3);
  cbr(b, p + "iconv4", 128, 192, 3);
  cbr(b, p + "upconv4.1", 64, 128, 3);
  cbr(b, p + "iconv3", 64, 128, 3);
  cbr(b, p + "upconv3.1", 32, 64, 3);
  cbr(b, p + "iconv2", 64, 64, 3);
}

// sepConv4d with BN: a [1,3,3] and a [3,3,1] 3-D conv, each followed by BatchNorm3d.
void sep_conv4d(Builder& b, const std::string& p, int64_t c) {
  b.tensor(p + ".conv1.0.weight", {c, c, 1, 3, 3});
  b.batchnorm(p + ".conv1.1", c);
  b.tensor(p + ".conv2.0.weight", {c, c, 3, 3, 1});
  b.batchnorm(p + ".conv2.1", c);
}
void sep_block(Builder& b, const std::string& p, int64_t c) {
  sep_conv4d(b, p + ".conv1", c);
  sep_conv4d(b, p + ".conv2", c);
}
// butterfly4D matching module `f6`..`f2` (§7.4).
void butterfly(Builder& b, const std::string& f, int64_t ca, int64_t cb, bool full) {
  b.tensor(f + ".proj.0.conv1.weight", {cb, ca, 1, 1, 1});
  b.batchnorm(f + ".proj.0.bn", cb);
  for (const std::string blk : {"conva1", "conva2", "convb3", "convb2", "convb1"}) sep_block(b, f + "." + blk, cb);
  for (const std::string blk : {"conva1", "conva2"}) {
    const std::string d = f + "." + blk + ".downsample";
    if (full) {
      b.tensor(d + ".conv1.0.weight", {cb, cb, 1, 1, 1});
      b.batchnorm(d + ".conv1.1", cb);
      b.tensor(d + ".conv2.0.weight", {cb, cb, 1, 1, 1});
      b.batchnorm(d + ".conv2.1", cb);
    } else {
      b.tensor(d + ".conv1.weight", {cb, cb, 1, 1, 1});
      b.batchnorm(d + ".bn", cb);
    }
  }
}
void p_module(Builder& b, const std::string& p, int64_t c) {
  b.tensor(p + ".conv1.weight", {c, c, 1, 3, 3});
  b.tensor(p + ".conv1.bias", {c});
  b.tensor(p + ".conv2.weight", {c, c, 3, 3, 1});
  b.tensor(p + ".conv2.bias", {c});
}

constexpr std::array<int64_t, 6> kFusionChannels{128, 128, 128, 96, 64, 32};
// dcN_conv1..7 (fusion) or dcN_convo.0..6 (out-of-range head): six VC layers and a plain conv.
void fusion(Builder& b, const std::string& p, const std::string& sep, int first_index, int64_t cin, int64_t kout) {
  int64_t in = cin;
  for (size_t i = 0; i < kFusionChannels.size(); ++i) {
    conv_bn(b, p + sep + std::to_string(first_index + static_cast<int>(i)), kFusionChannels[i], in);
    in = kFusionChannels[i];
  }
  b.conv(p + sep + std::to_string(first_index + 6), kout, 32, 3);
}

// bfmodule / bfmodule_feat (§7.6); proj3..proj6 are computed but never used.
void bf_module(Builder& b, const std::string& p, int64_t cin, int64_t cout, bool feat) {
  cbr(b, p + ".proj", 64, cin, 1);
  residual_block(b, p + ".res_block3.0", 64, 64, 2);
  residual_block(b, p + ".res_block5.0", 64, 64, 2);
  residual_block(b, p + ".res_block6.0", 64, 64, 2);
  residual_block(b, p + ".res_block7.0", 128, 64, 2);
  pyramid_pooling(b, p + ".pyramid_pooling");
  cbr(b, p + ".upconv6", 64, 128, 3);
  cbr(b, p + ".upconv5", 32, 64, 3);
  cbr(b, p + ".upconv4", 32, 64, 3);
  cbr(b, p + ".upconv3", 32, 64, 3);
  cbr(b, p + ".iconv5", 64, 128, 3);
  cbr(b, p + ".iconv4", 64, 96, 3);
  cbr(b, p + ".iconv3", 64, 96, 3);
  if (feat) {
    cbr(b, p + ".iconv2", 64, 96, 3);
    b.conv(p + ".proj2", cout, 64, 3);
  } else {
    cbr(b, p + ".iconv2.0", 64, 96, 3);
    b.conv(p + ".iconv2.1", cout, 64, 3);
  }
  b.unused([&] {
    b.conv(p + ".proj6", cout, 128, 3);
    for (const std::string n : {".proj5", ".proj4", ".proj3"}) b.conv(p + n, cout, 64, 3);
  });
}

struct FusionLevel {
  int level;
  int64_t cin, kout;
};
constexpr std::array<FusionLevel, 5> kFusionLevels{{{6, 192, 32}, {5, 256, 64}, {4, 320, 96}, {3, 320, 128}, {2, 368, 152}}};

void segnet_matching(Builder& b) {
  for (const std::string f : {"f6", "f5", "f4"}) butterfly(b, f, 128, 16, false);
  butterfly(b, "f3", 64, 16, false);
  butterfly(b, "f2", 64, 12, true);
  for (const std::string p : {"p6", "p5", "p4", "p3"}) p_module(b, p, 16);
  p_module(b, "p2", 12);
  for (const auto& lv : kFusionLevels) {
    const std::string n = "dc" + std::to_string(lv.level);
    fusion(b, n + "_conv", "", 1, lv.cin, lv.kout);
    // Only level 2's out-of-range head is used; the others are saved all the same.
    if (lv.level == 2) fusion(b, n + "_convo", ".", 0, lv.cin, 1);
    else b.unused([&] { fusion(b, n + "_convo", ".", 0, lv.cin, 1); });
  }
}

void segnet_heads(Builder& b, SegnetVariant variant) {
  b.unused([&] { conv_bn(b, "f3d2v1", 32, 64); });
  conv_bn(b, "f3d2v2", 32, 1);
  conv_bn(b, "f3d2v3", 32, 1);
  b.unused([&] {
    conv_bn(b, "f3d2v4", 32, 1);
    conv_bn(b, "f3d2v5", 32, 64);
    conv_bn(b, "f3d2v6", 32, 972);
  });
  bf_module(b, "f3d2", 64, 1, false);
  conv_bn(b, "dcnetv1", 32, 64);
  for (const std::string n : {"dcnetv2", "dcnetv3", "dcnetv4"}) conv_bn(b, n, 32, 1);
  b.unused([&] {
    conv_bn(b, "dcnetv5", 32, 972);
    conv_bn(b, "dcnetv6", 32, 4);
  });
  // exp_unc (SceneFlow model) adds an uncertainty channel to the depth-change output.
  bf_module(b, "dcnet", 128, variant == SegnetVariant::SceneFlow ? 2 : 1, false);
  for (int i = 1; i <= 8; ++i) conv_bn(b, "fgnetv" + std::to_string(i), 16, 1);
  conv_bn(b, "fgnetv9", 16, 3);
  conv_bn(b, "fgnetv10", 16, 3);
  bf_module(b, "fgnet", 160, 7, true);
}

// ---- MiDaS v2.1 (midas.md §4) -----------------------------------------------------------

struct BottleneckStage {
  std::string prefix;
  int blocks;
  int64_t planes;
  int64_t cin;
};

void resnext_encoder(Builder& b) {
  b.conv("pretrained.layer1.0", 64, 3, 7, false);
  b.batchnorm("pretrained.layer1.1", 64);
  const std::array<BottleneckStage, 4> stages{{{"pretrained.layer1.4", 3, 64, 64},
                                               {"pretrained.layer2", 4, 128, 256},
                                               {"pretrained.layer3", 23, 256, 512},
                                               {"pretrained.layer4", 3, 512, 1024}}};
  constexpr int64_t kGroups = 32;
  for (const auto& s : stages) {
    const int64_t width = 4 * s.planes, out = 4 * s.planes;  // ResNeXt 32x8d
    for (int i = 0; i < s.blocks; ++i) {
      const std::string p = s.prefix + "." + std::to_string(i);
      const int64_t in = i == 0 ? s.cin : out;
      b.conv(p + ".conv1", width, in, 1, false);
      b.batchnorm(p + ".bn1", width);
      b.conv(p + ".conv2", width, width / kGroups, 3, false);
      b.batchnorm(p + ".bn2", width);
      b.conv(p + ".conv3", out, width, 1, false);
      b.batchnorm(p + ".bn3", out);
      if (i == 0) {
        b.conv(p + ".downsample.0", out, in, 1, false);
        b.batchnorm(p + ".downsample.1", out);
      }
    }
  }
}

void midas_decoder(Builder& b) {
  const std::array<int64_t, 4> layer_channels{256, 512, 1024, 2048};
  for (size_t k = 0; k < layer_channels.size(); ++k)
    b.conv("scratch.layer" + std::to_string(k + 1) + "_rn", 256, layer_channels[k], 3, false);
  for (int r = 1; r <= 4; ++r) {
    for (int u = 1; u <= 2; ++u) {
      auto unit = [&] {
        for (int c = 1; c <= 2; ++c)
          b.conv("scratch.refinenet" + std::to_string(r) + ".resConfUnit" + std::to_string(u) + ".conv" + std::to_string(c), 256, 256, 3);
      };
      if (r == 4 && u == 1) b.unused(unit);  // refinenet4 has a single input: its first unit never runs
      else unit();
    }
  }
  b.conv("scratch.output_conv.0", 128, 256, 3);
  b.conv("scratch.output_conv.2", 32, 128, 3);
  b.conv("scratch.output_conv.4", 1, 32, 1);
}

}  // namespace

std::vector<ExpectedTensor> pwc() {
  Builder b;
  pwc_pyramid(b);
  pwc_decoder(b);
  pwc_context(b);
  return b.take();
}

std::vector<ExpectedTensor> pose() {
  Builder b;
  pose_body(b);
  return b.take();
}

std::vector<ExpectedTensor> vonet() {
  auto m = with_prefix("flowNet.", pwc());
  auto p = with_prefix("flowPoseNet.", pose());
  m.insert(m.end(), p.begin(), p.end());
  return m;
}

std::vector<ExpectedTensor> segnet(SegnetVariant variant) {
  Builder b;
  pspnet(b);
  segnet_matching(b);
  segnet_heads(b, variant);
  return b.take();
}

std::vector<ExpectedTensor> midas() {
  Builder b;
  resnext_encoder(b);
  midas_decoder(b);
  return b.take();
}

std::optional<std::vector<ExpectedTensor>> by_model_name(std::string_view model) {
  if (model == "pwc") return pwc();
  if (model == "pose") return pose();
  if (model == "vonet") return vonet();
  if (model == "segnet") return segnet(SegnetVariant::SceneFlow);
  if (model == "segnet-kitti") return segnet(SegnetVariant::Kitti);
  if (model == "midas") return midas();
  return std::nullopt;
}

bool is_ignored_extra(std::string_view model, std::string_view name) {
  if (model != "segnet" && model != "segnet-kitti") return false;
  for (std::string_view p : {"f_modules.", "p_modules.", "fuse_modules.", "oor_modules.", "det.", "mean_L", "mean_R"})
    if (name.starts_with(p)) return true;
  if (name == "iters") return true;
  // dcN_conv.K (the Sequential spelling of dcN_conv1..7), N = 2..6.
  return name.size() > 9 && name.starts_with("dc") && name.substr(3, 6) == "_conv." && name[2] >= '2' && name[2] <= '6';
}

std::vector<std::string> model_names() { return {"pwc", "pose", "vonet", "segnet", "segnet-kitti", "midas"}; }

bool is_batchnorm_buffer(std::string_view name) {
  return name.ends_with(".running_mean") || name.ends_with(".running_var") || name.ends_with(".num_batches_tracked");
}

int64_t element_count(const ExpectedTensor& t) {
  int64_t n = 1;
  for (int64_t d : t.shape) n *= d;
  return n;
}

int64_t parameter_count(const std::vector<ExpectedTensor>& manifest, bool required_only) {
  int64_t total = 0;
  for (const auto& t : manifest)
    if (!is_batchnorm_buffer(t.name) && (t.required || !required_only)) total += element_count(t);
  return total;
}

std::optional<std::string> identify(const weights::WeightStore& store) {
  for (const std::string& model : model_names())
    if (store.inspect(*by_model_name(model)).ok()) return model;
  return std::nullopt;
}

std::string describe_model(std::string_view model) {
  if (model == "pwc") return "matching-network file (PWC-DC, flownet.pkl)";
  if (model == "pose") return "pose-network file (VOFlowRes, posenet.pkl)";
  if (model == "vonet") return "combined VO file (flowNet + flowPoseNet, vonet_ft.pkl; give it as --vo-weights)";
  if (model == "segnet") return "SceneFlow segmentation-network file (segnet-sf.pth, two depth-change outputs)";
  if (model == "segnet-kitti") return "KITTI segmentation-network file (segnet-kitti.pth, one depth-change output)";
  if (model == "midas") return "MiDaS depth file (midas_v21_384.pt)";
  return std::string(model) + " file";
}

void check_network(const weights::WeightStore& store, const std::vector<ExpectedTensor>& manifest,
                   std::string_view network_name) {
  try {
    store.check(manifest, network_name);
  } catch (const weights::WeightError& e) {
    const auto other = store.prefix().empty() ? identify(store) : std::nullopt;
    if (!other) throw;
    throw weights::WeightError(store.source_name() + ": this is a " + describe_model(*other) + ", not " +
                               std::string(network_name) + " weights\n" + e.what());
  }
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

}  // namespace dytanvo::manifests
