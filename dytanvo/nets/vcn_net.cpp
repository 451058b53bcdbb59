#include "dytanvo/nets/vcn_net.h"

#include <limits>

#include "dytanvo/nn/layer_weights.h"
#include "runtime/error.h"
#include "runtime/ops/affine_expansion.h"
#include "runtime/ops/displacement_resize.h"
#include "runtime/ops/eltwise.h"
#include "runtime/ops/flow_regression.h"
#include "runtime/ops/pool.h"
#include "runtime/ops/l2_normalize.h"
#include "runtime/ops/softmax.h"
#include "runtime/ops/warp.h"

namespace dytanvo {
namespace {

using rt::Dims;
using rt::Shape;
using rt::Tensor;
using rt::ops::Activation;

constexpr int kMaxDisplacement = 4;
constexpr int kDisplacements = 2 * kMaxDisplacement + 1;
constexpr float kResidualScale = 1.0f / 200.0f;  // pred2 / 200 and dcnet(x) / 200 (§4, §5)

// Per level L = 0..4 (pyramid level 6..2, §3.1): feature channels, 4-D channels, hypotheses.
constexpr std::array<int, VcnNet::kLevels> kChannels{128, 128, 128, 64, 64};
constexpr std::array<int, VcnNet::kLevels> kCb{16, 16, 16, 16, 12};
constexpr std::array<int, 6> kFusionWidths{128, 128, 128, 96, 64, 32};
constexpr std::array<int, 6> kFusionDilations{1, 2, 4, 8, 16, 1};

std::string level_name(int l) { return std::to_string(6 - l); }

rt::ops::Epilogue relu_if(bool relu) { return relu ? rt::ops::Epilogue{Activation::ReLU} : rt::ops::Epilogue{}; }

// Cost-volume views: the [U*V, C, h, w] images the spatial convolutions see.
Tensor as_images(const Tensor& volume) {
  const Dims& d = volume.dims();
  return volume.reshaped({int(d[0] * d[1] * d[2]), int(d[3]), int(d[4]), int(d[5])});
}

// The fused flow's hypotheses: each level's own Cb, then every coarser level's (§3.2 step 7).
int hypotheses(int l) {
  int k = 0;
  for (int i = 0; i <= l; ++i) k += kCb[i];
  return k;
}

}  // namespace

void VcnNet::check_size(int h, int w) {
  if (h < 128 || w < 128 || h % 64 != 0 || w % 64 != 0)
    throw rt::RuntimeError("segmentation input " + std::to_string(h) + "x" + std::to_string(w) +
                           ": expected multiples of 64, at least 128 each (segnet.md §1.2)");
}

void VcnNet::check_volume_fits(const rt::Context& ctx, int h, int w) {
  // The finest level's 4-D cost volume is one tensor, bound whole by the ops that read it.
  const uint64_t volume = uint64_t(2 * kMaxDisplacement + 1) * (2 * kMaxDisplacement + 1) * kCb[kLevels - 1] *
                          uint64_t(h / 4) * (w / 4) * sizeof(float);
  uint64_t limit = ctx.info().max_storage_buffer_range;
  limit = std::min(limit, uint64_t(ctx.info().max_texel_buffer_elements) * sizeof(float));
  if (volume <= limit) return;
  const double pixels = double(limit) / volume * h * w;
  throw rt::RuntimeError("segmentation input " + std::to_string(h) + "x" + std::to_string(w) + ": its finest 4-D cost "
                         "volume takes " + std::to_string(volume >> 20) + " MiB, more than one binding of this device "
                         "reaches (" + std::to_string(limit >> 20) + " MiB), and splitting it is not implemented yet: "
                         "this device takes segmentation inputs of up to " + std::to_string(int64_t(pixels)) +
                         " pixels, e.g. 576x768 (raw frames up to 640x480)");
}

// ---- loading ---------------------------------------------------------------------------

VcnNet::Pspnet VcnNet::load_pspnet() {
  const std::string p = "pspnet.";
  const int h2 = h_ / 2, w2 = w_ / 2;
  auto at = [&](int scale) { return std::pair<int, int>{h_ / scale, w_ / scale}; };
  Pspnet s;
  s.conv1_1 = blocks_.cbr(p + "convbnrelu1_1", h2, w2, 2);
  s.conv1_2 = blocks_.cbr(p + "convbnrelu1_2", h2, w2);
  s.conv1_3 = blocks_.cbr(p + "convbnrelu1_3", h2, w2);
  s.res3 = blocks_.res_block(p + "res_block3.0", at(8).first, at(8).second);
  s.res5 = blocks_.res_block(p + "res_block5.0", at(16).first, at(16).second);
  s.res6 = blocks_.res_block(p + "res_block6.0", at(32).first, at(32).second);
  s.res7 = blocks_.res_block(p + "res_block7.0", at(64).first, at(64).second);
  s.pyramid = blocks_.pyramid_pooling(p + "pyramid_pooling", at(64).first, at(64).second);
  s.up6 = blocks_.cbr(p + "upconv6.1", at(32).first, at(32).second);
  s.iconv5 = blocks_.cbr(p + "iconv5", at(32).first, at(32).second);
  s.up5 = blocks_.cbr(p + "upconv5.1", at(16).first, at(16).second);
  s.iconv4 = blocks_.cbr(p + "iconv4", at(16).first, at(16).second);
  s.up4 = blocks_.cbr(p + "upconv4.1", at(8).first, at(8).second);
  s.iconv3 = blocks_.cbr(p + "iconv3", at(8).first, at(8).second);
  s.up3 = blocks_.cbr(p + "upconv3.1", at(4).first, at(4).second);
  s.iconv2 = blocks_.cbr(p + "iconv2", at(4).first, at(4).second);
  return s;
}

// The spatial convolution runs over a batch of U*V images: the direct kernel, which takes batches.
VcnNet::SepConv VcnNet::sep_conv(const std::string& key, int stride, bool full, bool batchnorm, int kernel) {
  auto read = [&](const std::string& conv) {
    if (!batchnorm) return read_conv3d(store_, key + "." + conv);
    const HostConv c = read_conv3d(store_, key + "." + conv + ".0");
    return fold_batchnorm(c, read_batchnorm(store_, key + "." + conv + ".1", c.cout));
  };
  const HostConv uv = read("conv2"), hw = read("conv1");
  SepConv s;
  s.stride = stride;
  s.hw_stride = full ? stride : 1;
  s.uv = rt::ops::displacement_conv_weights(program_, uv.key, uv.weight, uv.bias, uv.cout, uv.cin(), kernel, stride);
  s.hw = nn_.convs().load_direct(hw, s.hw_stride, kernel / 2);
  return s;
}

VcnNet::SepBlock VcnNet::sep_block(const std::string& key, int stride, bool full) {
  SepBlock b{sep_conv(key + ".conv1", stride, full, true), sep_conv(key + ".conv2", 1, false, true), {}, {}};
  if (stride == 1) return b;
  const std::string d = key + ".downsample";
  if (full) {
    b.downsample = sep_conv(d, stride, true, true, 1);
  } else {
    const HostConv c = read_conv3d(store_, d + ".conv1");
    const HostConv f = fold_batchnorm(c, read_batchnorm(store_, d + ".bn", c.cout));
    b.project = rt::ops::displacement_conv_weights(program_, f.key, f.weight, f.bias, f.cout, f.cin(), 1, stride);
  }
  return b;
}

VcnNet::Level VcnNet::load_level(int l) {
  const std::string n = level_name(l), f = "f" + n;
  Level lv;
  lv.channels = kChannels[l];
  lv.cb = kCb[l];
  lv.hypotheses = hypotheses(l);
  lv.h = h_ >> (6 - l);
  lv.w = w_ >> (6 - l);
  lv.full = l == kLevels - 1;
  const HostConv proj = read_conv3d(store_, f + ".proj.0.conv1");
  const HostConv folded = fold_batchnorm(proj, read_batchnorm(store_, f + ".proj.0.bn", proj.cout));
  lv.project = rt::ops::correlation4d_weights(program_, folded.key, folded.weight, folded.bias, folded.cout, folded.cin());
  lv.conva1 = sep_block(f + ".conva1", 2, lv.full);
  lv.conva2 = sep_block(f + ".conva2", 2, lv.full);
  lv.convb3 = sep_block(f + ".convb3", 1, lv.full);
  lv.convb2 = sep_block(f + ".convb2", 1, lv.full);
  lv.convb1 = sep_block(f + ".convb1", 1, lv.full);
  lv.p = sep_conv("p" + n, 1, false, false);
  for (int i = 0; i < 6; ++i)
    lv.fusion.push_back(blocks_.vc("dc" + n + "_conv" + std::to_string(i + 1), lv.h, lv.w, kFusionDilations[i]));
  lv.fusion.push_back(nn_.convs().load(store_, "dc" + n + "_conv7", lv.h, lv.w));
  return lv;
}

VcnNet::VcnNet(rt::Program& program, const weights::WeightStore& store, manifests::SegnetVariant variant, int h, int w,
               bool keep_intermediates)
    : program_(program),
      store_(store),
      h_(h),
      w_(w),
      exp_unc_(variant == manifests::SegnetVariant::SceneFlow),
      nn_(program, keep_intermediates),
      blocks_(nn_, store) {
  check_size(h, w);
  check_volume_fits(program.context(), h, w);
  manifests::check_network(store, manifests::segnet(variant),
                           variant == manifests::SegnetVariant::Kitti ? "KITTI segmentation network (segnet-kitti.pth)"
                                                                      : "SceneFlow segmentation network (segnet-sf.pth)");
  input_ = program.persistent({2, 3, h, w}, "vcn_input");
  psp_ = load_pspnet();
  for (int l = 0; l < kLevels; ++l) levels_[l] = load_level(l);
  const int h4 = h / 4, w4 = w / 4;
  for (int i = 0; i < 6; ++i) oor_.push_back(blocks_.vc("dc2_convo." + std::to_string(i), h4, w4, kFusionDilations[i]));
  oor_.push_back(nn_.convs().load(store, "dc2_convo.6", h4, w4));
  f3d2v2_ = blocks_.vc("f3d2v2", h4, w4);
  f3d2v3_ = blocks_.vc("f3d2v3", h4, w4);
  f3d2_ = blocks_.bf_module("f3d2", h4, w4);
  dcnetv1_ = blocks_.vc("dcnetv1", h4, w4);
  dcnetv2_ = blocks_.vc("dcnetv2", h4, w4);
  dcnetv3_ = blocks_.vc("dcnetv3", h4, w4);
  dcnetv4_ = blocks_.vc("dcnetv4", h4, w4);
  dcnet_ = blocks_.bf_module("dcnet", h4, w4);
}

// ---- recording -------------------------------------------------------------------------

void VcnNet::begin_stage(const std::string& name) {
  if (nn_.keeping()) stage_segments_.push_back(program_.begin_segment(name));
}

// One frame's pspnet (§2) into batch item `item` of the five feature tensors.
void VcnNet::pspnet(const Tensor& image, const std::array<Tensor, kLevels>& features, int item) {
  const std::string t = "pspnet" + std::to_string(item);
  auto make = [&](int c, int scale, const std::string& n) { return program_.intermediate({1, c, h_ / scale, w_ / scale}, t + "." + n); };
  auto feature = [&](int l) { return features[l].slice(0, item, 1); };
  Tensor a = make(16, 2, "conv1_1"), b = make(16, 2, "conv1_2"), c = make(32, 2, "conv1_3");
  blocks_.conv(t + ".convbnrelu1_1", image, psp_.conv1_1, a, true);
  blocks_.conv(t + ".convbnrelu1_2", a, psp_.conv1_2, b, true);
  blocks_.conv(t + ".convbnrelu1_3", b, psp_.conv1_3, c, true);
  // Each decoder input is [skip | upconv]: the skip is written straight into its slice.
  Tensor cat2 = make(64, 4, "cat2"), cat3 = make(128, 8, "cat3"), cat4 = make(192, 16, "cat4"), cat5 = make(192, 32, "cat5");
  Tensor pool1 = cat2.channels(0, 32), rconv3 = cat3.channels(0, 64), conv4e = cat4.channels(0, 128),
         conv5e = cat5.channels(0, 128);
  rt::ops::pool(program_, t + ".pool1", rt::ops::PoolMode::Max, c, pool1, rt::ops::PoolGeometry::square(3, 2, 1));
  blocks_.res_block(psp_.res3, pool1, rconv3, t + ".res_block3");
  blocks_.res_block(psp_.res5, rconv3, conv4e, t + ".res_block5");
  blocks_.res_block(psp_.res6, conv4e, conv5e, t + ".res_block6");
  Tensor conv6e = make(128, 64, "conv6e");
  blocks_.res_block(psp_.res7, conv5e, conv6e, t + ".res_block7");
  blocks_.pyramid(psp_.pyramid, conv6e, feature(0), t + ".pyramid_pooling");
  blocks_.upconv(psp_.up6, feature(0), cat5.channels(128, 64), t + ".upconv6");
  blocks_.conv(t + ".iconv5", cat5, psp_.iconv5, feature(1), true);
  blocks_.upconv(psp_.up5, feature(1), cat4.channels(128, 64), t + ".upconv5");
  blocks_.conv(t + ".iconv4", cat4, psp_.iconv4, feature(2), true);
  blocks_.upconv(psp_.up4, feature(2), cat3.channels(64, 64), t + ".upconv4");
  blocks_.conv(t + ".iconv3", cat3, psp_.iconv3, feature(3), true);
  blocks_.upconv(psp_.up3, feature(3), cat2.channels(32, 32), t + ".upconv3");
  blocks_.conv(t + ".iconv2", cat2, psp_.iconv2, feature(4), true);
}

// sepConv4d (§3.3): the displacement-plane conv, ReLU, the spatial conv; with `relu_out` a ReLU
// after it (and the residual added before), as sepConv4dBlock applies them.
Tensor VcnNet::sep(const SepConv& s, const Tensor& x, bool relu_out, const Tensor* residual, const std::string& name) {
  const Dims uv_dims = rt::ops::displacement_conv_output_dims(x.dims(), s.uv);
  Tensor a = program_.intermediate_nd(uv_dims, name + ".conv2");
  rt::ops::displacement_conv(program_, name + ".conv2", x, s.uv, a, relu_if(true));
  nn_.count_macs(double(a.dims().numel()) * s.uv.cin * s.uv.kernel * s.uv.kernel);
  const int oh = (int(uv_dims[4]) - 1) / s.hw_stride + 1, ow = (int(uv_dims[5]) - 1) / s.hw_stride + 1;
  Tensor b = program_.intermediate_nd({uv_dims[0], uv_dims[1], uv_dims[2], uv_dims[3], oh, ow}, name + ".conv1");
  Tensor rb = residual ? as_images(*residual) : Tensor();
  nn_.conv(name + ".conv1", as_images(a), s.hw, as_images(b), relu_if(relu_out), residual ? &rb : nullptr);
  return b;
}

// sepConv4dBlock: ReLU(shortcut + conv2(ReLU(conv1(x)))).
Tensor VcnNet::sep_block(const SepBlock& b, const Tensor& x, const std::string& name) {
  Tensor out = sep(b.conv1, x, true, nullptr, name + ".conv1");
  Tensor shortcut = x;
  if (b.project) {
    shortcut = program_.intermediate_nd(rt::ops::displacement_conv_output_dims(x.dims(), *b.project), name + ".downsample");
    rt::ops::displacement_conv(program_, name + ".downsample", x, *b.project, shortcut);
    nn_.count_macs(double(shortcut.dims().numel()) * b.project->cin);
  } else if (b.downsample) {
    shortcut = sep(*b.downsample, x, false, nullptr, name + ".downsample");
  }
  return sep(b.conv2, out, true, &shortcut, name + ".conv2");
}

// butterfly4D (§3.3) on the projected volume: down twice, back up adding each finer branch.
Tensor VcnNet::butterfly(const Level& lv, const Tensor& cost, const std::string& name) {
  Tensor out1 = sep_block(lv.conva1, cost, name + ".conva1");
  Tensor out2 = sep_block(lv.conva2, out1, name + ".conva2");
  out2 = sep_block(lv.convb3, out2, name + ".convb3");
  auto up_add = [&](const Tensor& coarse, const Tensor& fine, const std::string& n) {
    const Dims& c = coarse.dims();
    const Dims& f = fine.dims();
    Tensor sum = program_.intermediate_nd(f, n);
    if (!lv.full) {
      rt::ops::displacement_resize(program_, n, coarse, sum, &fine);
      return sum;
    }
    Tensor uv = program_.intermediate_nd({c[0], f[1], f[2], c[3], c[4], c[5]}, n + ".uv");
    rt::ops::displacement_resize(program_, n + ".uv", coarse, uv);
    Tensor fine_images = as_images(fine);
    rigidmask_bilinear(program_, n + ".hw", as_images(uv), as_images(sum), 1.0f, &fine_images);
    return sum;
  };
  out1 = sep_block(lv.convb2, up_add(out2, out1, name + ".up2"), name + ".convb2");
  return sep_block(lv.convb1, up_add(out1, cost, name + ".up1"), name + ".convb1");
}

void VcnNet::level(int l, const Tensor& features, const Tensor* coarser_flow, const Outputs& out) {
  const Level& lv = levels_[l];
  const std::string n = "level" + std::to_string(l);
  const Shape fs{1, lv.channels, lv.h, lv.w};
  const Tensor c1 = features.slice(0, 0, 1), c2 = features.slice(0, 1, 1);
  Tensor c1n = program_.intermediate(fs, n + ".c1n"), c2n = program_.intermediate(fs, n + ".c2n");
  rt::ops::l2_normalize(program_, n + ".c1n", c1, c1n);
  rt::ops::l2_normalize(program_, n + ".c2n", c2, c2n);
  Tensor target = c2n, up_flow;
  if (coarser_flow) {
    up_flow = nn_.make({1, 2, lv.h, lv.w}, "up_flow" + std::to_string(l));
    rigidmask_bilinear(program_, n + ".up_flow", *coarser_flow, up_flow, 2.0f);
    target = program_.intermediate(fs, n + ".warp");
    rt::ops::WarpOptions warp;
    warp.mode = rt::ops::WarpMode::Rigidmask;
    rt::ops::warp(program_, n + ".warp", c2n, up_flow, target, warp);
  }
  Tensor cost = program_.intermediate_nd(rt::ops::correlation4d_output_dims(fs, lv.cb, kMaxDisplacement), n + ".corr");
  rt::ops::correlation4d(program_, n + ".corr", c1n, target, lv.project, cost);
  // The per-channel products (the spec's correlation row) and the projection of each.
  nn_.count_macs(double(kDisplacements * kDisplacements) * lv.h * lv.w * lv.channels +
                 double(cost.dims().numel()) * lv.channels);
  Tensor filtered = butterfly(lv, cost, n + ".f");
  filtered = sep(lv.p, filtered, false, nullptr, n + ".p");

  // [entropies (2K) | hypotheses (2K) | c1 (C)], the fusion's input (§3.2 step 9).
  const int k2 = 2 * lv.hypotheses, own = 2 * lv.cb;
  Tensor x = nn_.make({1, 2 * k2 + lv.channels, lv.h, lv.w}, "fusion_in" + std::to_string(l));
  fusion_in_[l] = x;
  Tensor ent = x.channels(0, k2), hyp = x.channels(k2, k2);
  rt::ops::FlowRegressionOptions reg;
  if (coarser_flow) reg.base = &up_flow;
  rt::ops::flow_regression(program_, n + ".flow_reg", filtered, hyp.channels(0, own), ent.channels(0, own), reg);
  if (l > 0) {  // the coarser levels' hypotheses, flows x2 (§3.2 step 7)
    const Tensor& prev = fusion_in_[l - 1];
    const int pk2 = 2 * levels_[l - 1].hypotheses;
    rigidmask_bilinear(program_, n + ".hyp_up", prev.channels(pk2, pk2), hyp.channels(own, pk2), 2.0f);
    rigidmask_bilinear(program_, n + ".ent_up", prev.channels(0, pk2), ent.channels(own, pk2));
  }
  rt::ops::copy(program_, n + ".c1", c1, x.channels(2 * k2, lv.channels));

  auto conv_stack = [&](const std::vector<ConvLayer>& layers, const Tensor& out_t, const std::string& tag) {
    Tensor y = x;
    for (size_t i = 0; i + 1 < layers.size(); ++i) {
      Tensor next = program_.intermediate({1, kFusionWidths[i], lv.h, lv.w}, tag + std::to_string(i + 1));
      blocks_.conv(tag + std::to_string(i + 1), y, layers[i], next, true);
      y = next;
    }
    blocks_.conv(tag + std::to_string(layers.size()), y, layers.back(), out_t, false);
  };
  begin_stage("level" + std::to_string(l) + ".fusion");
  Tensor va = nn_.make({1, k2, lv.h, lv.w}, "va" + std::to_string(l));
  conv_stack(lv.fusion, va, "dc" + level_name(l) + "_conv");
  rt::ops::softmax_weighted_sum(program_, n + ".fuse", va, hyp, flows_[l], 2);
  if (l == kLevels - 1) conv_stack(oor_, out.oor, "dc2_convo.");
}

// The optical expansion and the depth-change net (§4, §5).
void VcnNet::expansion(const Outputs& out) {
  const int h4 = h_ / 4, w4 = w_ / 4;
  const Shape one{1, 1, h4, w4};
  Tensor exp2 = nn_.make(one, "exp2"), err2 = nn_.make(one, "err2"), neg_log = nn_.make(one, "neg_log_exp2");
  rt::ops::affine_expansion(program_, "affine", out.flow, exp2, err2, neg_log);
  Tensor x64 = program_.intermediate({1, 64, h4, w4}, "f3d2.in");
  blocks_.conv("f3d2v2", neg_log, f3d2v2_, x64.channels(0, 32), true);
  blocks_.conv("f3d2v3", err2, f3d2v3_, x64.channels(32, 32), true);
  Tensor pred = nn_.make(one, "f3d2_pred");
  blocks_.bf_module(f3d2_, x64, pred, "f3d2");
  // dchange2 = -ln(exp2) + pred2 / 200, computed as the reference does (a multiply by 1/200).
  Tensor scaled = program_.intermediate(one, "f3d2.scaled"), dchange_q = nn_.make(one, "dchange2_pre");
  rt::ops::scale_shift(program_, "f3d2.scale", pred, kResidualScale, 0.0f, scaled);
  rt::ops::add(program_, "dchange2_pre", neg_log, scaled, dchange_q);

  Tensor x128 = program_.intermediate({1, 128, h4, w4}, "dcnet.in");
  blocks_.conv("dcnetv1", features_[kLevels - 1].slice(0, 0, 1), dcnetv1_, x128.channels(0, 32), true);
  blocks_.conv("dcnetv2", dchange_q, dcnetv2_, x128.channels(32, 32), true);
  blocks_.conv("dcnetv3", neg_log, dcnetv3_, x128.channels(64, 32), true);
  blocks_.conv("dcnetv4", err2, dcnetv4_, x128.channels(96, 32), true);
  const int outs = exp_unc_ ? 2 : 1;
  Tensor raw = program_.intermediate({1, outs, h4, w4}, "dcnet.out"), dcneto = nn_.make({1, outs, h4, w4}, "dcneto");
  blocks_.bf_module(dcnet_, x128, raw, "dcnet");
  rt::ops::scale_shift(program_, "dcnet.scale", raw, kResidualScale, 0.0f, dcneto);
  Tensor dchange4 = nn_.make(one, "dchange2_quarter");
  rt::ops::add(program_, "dchange2", dchange_q, dcneto.channels(0, 1), dchange4);
  rigidmask_bilinear(program_, "dchange2.up", dchange4, out.dchange);
  if (exp_unc_)
    rigidmask_bilinear(program_, "dc_unc.up", dcneto.channels(1, 1), out.dc_unc);
  else  // zeros, whatever dchange holds (nothing exceeds +Inf, and NaN compares false)
    rt::ops::threshold(program_, "dc_unc.zero", out.dchange, std::numeric_limits<float>::infinity(), out.dc_unc);
}

VcnNet::Outputs VcnNet::make_outputs(const std::string& tag) {
  return {program_.persistent({1, 2, h_ / 4, w_ / 4}, tag + ".flow"), program_.persistent({1, 1, h_ / 4, w_ / 4}, tag + ".oor"),
          program_.persistent({1, 1, h_, w_}, tag + ".dchange"), program_.persistent({1, 1, h_, w_}, tag + ".dc_unc")};
}

void VcnNet::record(const Outputs& out) {
  begin_stage("pspnet");
  nn_.keep("input", input_);
  for (int l = 0; l < kLevels; ++l)
    features_[l] = nn_.make({2, kChannels[l], h_ >> (6 - l), w_ >> (6 - l)}, "conv" + level_name(l));
  for (int item = 0; item < 2; ++item) pspnet(input_.slice(0, item, 1), features_, item);
  for (int l = 0; l < kLevels; ++l) {
    begin_stage("level" + std::to_string(l) + ".matching");
    flows_[l] = l == kLevels - 1 ? out.flow : nn_.make({1, 2, levels_[l].h, levels_[l].w}, "flow" + std::to_string(l));
    level(l, features_[l], l > 0 ? &flows_[l - 1] : nullptr, out);
  }
  nn_.keep("flow4", out.flow);
  nn_.keep("oor", out.oor);
  begin_stage("expansion");
  expansion(out);
  nn_.keep("dchange", out.dchange);
  nn_.keep("dc_unc", out.dc_unc);
}

}  // namespace dytanvo
