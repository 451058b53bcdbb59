#include "dytanvo/nets/pwc_net.h"

#include "dytanvo/manifests/manifests.h"
#include "runtime/error.h"
#include "runtime/ops/correlation.h"
#include "runtime/ops/eltwise.h"
#include "runtime/ops/pixel_shuffle.h"
#include "runtime/ops/warp.h"

namespace dytanvo {
namespace {

using rt::Shape;
using rt::Tensor;
using rt::ops::ChannelLayout;

constexpr int kDenseGrowth[5] = {128, 128, 96, 64, 32};
constexpr int kDenseOut = 448;  // 128 + 128 + 96 + 64 + 32
constexpr int kCorrChannels = 81;
// Level-input channels: corr (81) at level 6; corr + c1l + up-flow (2) + up-feat (2) below.
int level_input_channels(int level) { return level == 6 ? kCorrChannels : kCorrChannels + PwcNet::kChannels[level] + 4; }
// Flow units are input px / 20; level l pixels are 2^l input pixels (spec §6.3).
float warp_scale(int level) { return 20.0f / float(1 << level); }
constexpr int kContextDilation[7] = {1, 2, 4, 8, 16, 1, 1};

}  // namespace

void PwcNet::check_size(int height, int width) {
  if (height <= 0 || width <= 0 || height % 64 != 0 || width % 64 != 0)
    throw rt::RuntimeError("PWC-Net input " + std::to_string(height) + "x" + std::to_string(width) +
                           " is invalid: height and width must be positive multiples of 64");
}

PwcNet::PwcNet(rt::Program& program, const weights::WeightStore& store, int height, int width, bool keep_intermediates)
    : program_(program), height_(height), width_(width), nn_(program, keep_intermediates), convs_(nn_.convs()) {
  check_size(height, width);
  manifests::check_network(store, manifests::pwc(), "PWC-DC matching network");
  for (int l = 1; l <= 6; ++l) {
    const std::string n = std::to_string(l);
    // Level 6 runs its stride-2 convolution `conv6aa` first (spec §3).
    const std::array<std::string, 3> keys =
        l < 6 ? std::array<std::string, 3>{"conv" + n + "a", "conv" + n + "aa", "conv" + n + "b"}
              : std::array<std::string, 3>{"conv6aa", "conv6a", "conv6b"};
    for (int k = 0; k < 3; ++k)
      pyramid_weights_[l][k] = convs_.load(store, keys[k] + ".0", height >> l, width >> l, k == 0 ? 2 : 1);
  }
  for (int l = 6; l >= 2; --l) {
    const std::string n = std::to_string(l);
    const int h = height >> l, w = width >> l;
    for (int k = 0; k < 5; ++k)
      levels_[l].dense[k] = convs_.load_shared(store, "conv" + n + "_" + std::to_string(k) + ".0", h, w);
    // The 2-output flow predictor reads the same D as the dense layers, so it shares their input
    // transform.
    levels_[l].predict = convs_.load_like(store, "predict_flow" + n, h, w, levels_[l].dense[0]);
    if (l > 2) {
      levels_[l].deconv = load_deconv(program, store, "deconv" + n);
      // The feature upsampler reads D too: a 3x3 convolution with one output per (channel,
      // phase) from the shared transform, then a pixel shuffle (see load_upsampler_like).
      levels_[l].upfeat = convs_.load_upsampler_like(store, "upfeat" + n, h, w, levels_[l].dense[0]);
    }
  }
  // dc_conv1 reads level 2's dense block whole, from its shared transform.
  context_[0] = convs_.load_shared(store, "dc_conv1.0", height >> 2, width >> 2);
  for (int k = 1; k < 7; ++k) {
    const std::string key = "dc_conv" + std::to_string(k + 1) + (k < 6 ? ".0" : "");
    context_[k] = convs_.load(store, key, height >> 2, width >> 2, 1, kContextDilation[k], kContextDilation[k]);
  }
}

void PwcNet::conv(const std::string& name, const Tensor& x, const ConvLayer& w, const Tensor& out, bool leaky,
                  const Tensor* residual, const rt::ops::WinogradLayout& layout) {
  nn_.conv(name, x, w, out, {leaky ? rt::ops::Activation::LeakyReLU : rt::ops::Activation::None, 0.1f}, residual,
           layout);
}

PwcNet::Pyramid PwcNet::make_pyramid(const std::string& tag) {
  Pyramid p;
  for (int l = 1; l <= 6; ++l) {
    p.level[l] = program_.persistent({1, kChannels[l], height_ >> l, width_ >> l}, tag + "_" + std::to_string(l));
    nn_.keep(p.level[l].name(), p.level[l]);
  }
  return p;
}

void PwcNet::pyramid(const Tensor& image, const Pyramid& out, const std::string& tag) {
  rt::expect_shape("PWC pyramid", "image", image, {1, 3, height_, width_});
  const double macs_before = nn_.macs();
  Tensor x = image;
  for (int l = 1; l <= 6; ++l) {
    const Shape s{1, kChannels[l], height_ >> l, width_ >> l};
    const std::string n = tag + "_" + std::to_string(l);
    Tensor a = program_.intermediate(s, n + "a"), b = program_.intermediate(s, n + "aa");
    const auto a_layout = convs_.handover(pyramid_weights_[l][0], pyramid_weights_[l][1]);
    conv(n + ".conv_a", x, pyramid_weights_[l][0], a, true, nullptr, {ChannelLayout::Planar, a_layout});
    const auto b_layout = convs_.handover(pyramid_weights_[l][1], pyramid_weights_[l][2]);
    conv(n + ".conv_aa", a, pyramid_weights_[l][1], b, true, nullptr, {a_layout, b_layout});
    conv(n + ".conv_b", b, pyramid_weights_[l][2], out.level[l], true, nullptr, {b_layout, ChannelLayout::Planar});
    x = out.level[l];
  }
  pyramid_macs_ = nn_.macs() - macs_before;  // one pyramid's, however many are recorded
}

// D = [conv4 (32), conv3 (64), conv2 (96), conv1 (128), conv0 (128), x_l]: the newest output
// goes first, and each convolution reads everything after its own output slice.
void PwcNet::dense_block(int level, const Tensor& d) {
  int start = kDenseOut;
  for (int k = 0; k < 5; ++k) {
    const int out_start = start - kDenseGrowth[k];
    conv("conv" + std::to_string(level) + "_" + std::to_string(k), d.channels(start, d.c() - start),
         levels_[level].dense[k], d.channels(out_start, kDenseGrowth[k]), true);
    start = out_start;
  }
}

Tensor PwcNet::level_input(int level, const Pyramid& f1, const Pyramid& f2, const Tensor& d_prev) {
  const std::string n = std::to_string(level);
  const int h = height_ >> level, w = width_ >> level, c = kChannels[level];
  Tensor d = nn_.make({1, kDenseOut + level_input_channels(level), h, w}, "dense_" + n);
  Tensor x = d.channels(kDenseOut, level_input_channels(level));
  nn_.keep("corr_" + n, x.channels(0, kCorrChannels));
  if (level == 6) {
    rt::ops::correlation(program_, "corr6", f1.level[6], f2.level[6], x);
    return d;
  }
  const Level& prev = levels_[level + 1];
  const std::string np = std::to_string(level + 1);
  Tensor flow = nn_.make({1, 2, h / 2, w / 2}, "flow_" + np);
  conv("predict_flow" + np, d_prev, prev.predict, flow, false);
  Tensor up = x.channels(kCorrChannels + c, 2), uf = x.channels(kCorrChannels + c + 2, 2);
  nn_.keep("up_flow_" + n, up);
  nn_.keep("up_feat_" + n, uf);
  rt::ops::conv_transpose2d(program_, "deconv" + np, flow, prev.deconv, up);
  Tensor phases = program_.intermediate({1, prev.upfeat.cout, h / 2, w / 2}, "upfeat" + np + ".phases");
  convs_.record("upfeat" + np + ".phases", d_prev, prev.upfeat, phases, {});
  rt::ops::pixel_shuffle(program_, "upfeat" + np, phases, 2, uf);
  nn_.count_macs(rt::ops::conv_transpose2d_macs(flow.shape(), prev.deconv) +
                 ConvPlanner::upsampler_macs(d_prev.shape(), prev.upfeat));
  // The warped features feed only the correlation, which reads them in channel quads (one RGBA
  // fetch per pixel and 4 channels; the stage took about half the time).
  Tensor warped = nn_.make({1, c, h, w}, "warp_" + n, rt::ops::ChannelLayout::ChannelQuads);
  Tensor mask = nn_.keeping() ? nn_.make({1, 1, h, w}, "warp_mask_" + n) : Tensor();
  rt::ops::WarpOptions wo;
  wo.scale = warp_scale(level);
  wo.mask_out = nn_.keeping() ? &mask : nullptr;
  wo.output = rt::ops::ChannelLayout::ChannelQuads;
  rt::ops::warp(program_, "warp" + n, f2.level[level], up, warped, wo);
  rt::ops::CorrelationOptions co;
  co.f2_layout = rt::ops::ChannelLayout::ChannelQuads;
  rt::ops::correlation(program_, "corr" + n, f1.level[level], warped, x.channels(0, kCorrChannels), co);
  rt::ops::copy(program_, "c1_" + n + "_into_x", f1.level[level], x.channels(kCorrChannels, c));
  return d;
}

void PwcNet::decode(const Pyramid& f1, const Pyramid& f2, const Tensor& flow) {
  rt::expect_shape("PWC decode", "flow", flow, {1, 2, height_ / 4, width_ / 4});
  const double macs_before = nn_.macs();
  Tensor d;
  for (int level = 6; level >= 2; --level) {
    d = level_input(level, f1, f2, d);
    nn_.keep("x_" + std::to_string(level), d.channels(kDenseOut, d.c() - kDenseOut));
    // The dense layers read ever longer suffixes of D, and the flow predictor (recorded with the
    // next level's input) and level 2's dc_conv1 all of it: each channel's Winograd transform is
    // computed once. The next level's sharing replaces this one.
    convs_.share_input_transform(d, 0);
    dense_block(level, d);
  }
  const Shape s{1, 2, height_ / 4, width_ / 4};
  Tensor predicted = nn_.make(s, "flow_2_pred");
  conv("predict_flow2", d, levels_[2].predict, predicted, false);
  // Context network on D2; its last layer adds the predicted flow in its epilogue (spec §7).
  // Its activations go in channel quads from its dilated layers on, or from the first where the
  // program takes the wide stores (ConvPlanner::handover).
  Tensor x = d;
  ChannelLayout x_layout = ChannelLayout::Planar;
  for (int k = 0; k < 6; ++k) {
    Tensor y = program_.intermediate({1, context_[k].cout, s.h, s.w}, "dc_conv" + std::to_string(k + 1));
    const ChannelLayout y_layout = convs_.handover(context_[k], context_[k + 1]);
    conv("dc_conv" + std::to_string(k + 1), x, context_[k], y, true, nullptr, {x_layout, y_layout});
    x = y, x_layout = y_layout;
  }
  convs_.end_input_sharing();  // D2, which dc_conv1 read whole, is shared no longer
  conv("dc_conv7", x, context_[6], flow, false, &predicted, {x_layout, ChannelLayout::Planar});
  decoder_macs_ = nn_.macs() - macs_before;
}

}  // namespace dytanvo
