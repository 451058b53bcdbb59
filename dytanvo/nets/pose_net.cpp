#include "dytanvo/nets/pose_net.h"

#include "dytanvo/manifests/manifests.h"
#include "runtime/error.h"
#include "runtime/ops/eltwise.h"
#include "runtime/ops/linear.h"

namespace dytanvo {
namespace {

using rt::Shape;
using rt::Tensor;

constexpr int kBlocks[5] = {3, 4, 6, 7, 3};        // layer1..layer5
constexpr int kWidths[5] = {64, 128, 128, 256, 256};
constexpr float kPoseNorm[6] = {0.13f, 0.13f, 0.13f, 0.013f, 0.013f, 0.013f};

int half_up(int n) { return (n + 1) / 2; }  // a 3x3/s2/p1 (or 1x1/s2) convolution's output size

}  // namespace

void PoseNet::check_grid(int h, int w) {
  // Six stride-2 stages must leave exactly 2x3 for the 1536-wide heads (spec §6).
  if ((h + 63) / 64 != 2 || (w + 63) / 64 != 3)
    throw rt::RuntimeError("pose network: flow grid " + std::to_string(h) + "x" + std::to_string(w) +
                           " does not reduce to 2x3 (needs 65..128 rows and 129..192 columns, i.e. network input "
                           "height 320/384/448/512 and width 576/640/704/768)");
}

PoseNet::PoseNet(rt::Program& program, const weights::WeightStore& store, int h, int w, bool keep_intermediates)
    : program_(program), h_(h), w_(w), nn_(program, keep_intermediates), convs_(nn_.convs()) {
  check_grid(h, w);
  manifests::check_network(store, manifests::pose(), "VOFlowRes pose network");
  // Each layer is loaded for its output size: the 3x3 stride-1 ones on the larger maps get
  // Winograd where ConvPlanner's measured rules pick it.
  int oh = half_up(h), ow = half_up(w);
  for (int k = 0; k < 3; ++k)
    first_[k] = convs_.load(store, "firstconv." + std::to_string(k) + ".0", oh, ow, k == 0 ? 2 : 1);
  for (int l = 0; l < 5; ++l) {
    oh = half_up(oh), ow = half_up(ow);
    std::vector<Block> blocks(kBlocks[l]);
    for (int b = 0; b < kBlocks[l]; ++b) {
      const std::string key = "layer" + std::to_string(l + 1) + "." + std::to_string(b);
      const int stride = b == 0 ? 2 : 1;
      blocks[b].conv1 = convs_.load(store, key + ".conv1.0", oh, ow, stride);
      blocks[b].conv2 = convs_.load(store, key + ".conv2", oh, ow);
      if (b == 0) blocks[b].downsample = convs_.load(store, key + ".downsample", oh, ow, 2, 0);
    }
    layers_.push_back(std::move(blocks));
  }
  const char* keys[3] = {"0.0", "1.0", "2"};
  for (int k = 0; k < 3; ++k) {
    trans_[k] = load_linear(program, store, std::string("voflow_trans.") + keys[k]);
    rot_[k] = load_linear(program, store, std::string("voflow_rot.") + keys[k]);
  }
  input_ = program.persistent({1, 5, h, w}, "pose_input");
  nn_.keep("input", input_);
}

void PoseNet::conv(const std::string& name, const Tensor& x, const ConvLayer& w, const Tensor& out, bool relu,
                   const Tensor* residual, const rt::ops::WinogradLayout& layout) {
  nn_.conv(name, x, w, out, {relu ? rt::ops::Activation::ReLU : rt::ops::Activation::None}, residual, layout);
}

void PoseNet::record(const Tensor& flow, const Tensor& mask, const Tensor& raw, const std::string& tag) {
  rt::expect_shape(tag, "flow", flow, {1, 2, h_, w_});
  rt::expect_shape(tag, "mask", mask, {1, 1, h_, w_});
  rt::expect_shape(tag, "raw motion", raw, {1, 6, 1, 1});
  const double macs_before = nn_.macs();
  // Input: flow zeroed where mask > 0 (2), 1 - mask (1), intrinsics (2, written once).
  rt::ops::zero_where_mask(program_, tag + ".mask_flow", flow, mask, input_.channels(0, 2));
  rt::ops::one_minus(program_, tag + ".one_minus_mask", mask, input_.channels(2, 1));

  // A layer hands its output to a Winograd consumer in channel quads where ConvPlanner::handover
  // says so; the rest stays planar.
  using rt::ops::ChannelLayout;
  ChannelLayout layout = convs_.handover(first_[0], first_[1]);
  Tensor x = nn_.make({1, 32, half_up(h_), half_up(w_)}, "firstconv_0", layout);
  conv(tag + ".firstconv.0", input_, first_[0], x, true, nullptr, {ChannelLayout::Planar, layout});
  for (int k = 1; k < 3; ++k) {
    const ChannelLayout out_layout = k == 1 ? convs_.handover(first_[1], first_[2]) : ChannelLayout::Planar;
    Tensor y = nn_.make(x.shape(), "firstconv_" + std::to_string(k), out_layout);
    conv(tag + ".firstconv." + std::to_string(k), x, first_[k], y, true, nullptr, {layout, out_layout});
    x = y, layout = out_layout;
  }
  for (int l = 0; l < 5; ++l) {
    const Shape s{1, kWidths[l], half_up(x.h()), half_up(x.w())};
    for (size_t b = 0; b < layers_[l].size(); ++b) {
      const Block& blk = layers_[l][b];
      const std::string name = tag + ".layer" + std::to_string(l + 1) + "." + std::to_string(b);
      Tensor shortcut = x;
      if (blk.downsample) {
        shortcut = program_.intermediate(s, name + ".downsample");
        conv(name + ".downsample", x, *blk.downsample, shortcut, false);
      }
      Tensor y = program_.intermediate(s, name + ".conv1");
      const ChannelLayout y_layout = convs_.handover(blk.conv1, blk.conv2);
      conv(name + ".conv1", x, blk.conv1, y, true, nullptr, {ChannelLayout::Planar, y_layout});
      // out = ReLU(conv2(y) + shortcut): the add and the ReLU are the convolution's epilogue.
      const bool last = b + 1 == layers_[l].size();
      Tensor out = last ? nn_.make(s, "layer" + std::to_string(l + 1)) : program_.intermediate(s, name + ".out");
      conv(name + ".conv2", y, blk.conv2, out, true, &shortcut, {y_layout, ChannelLayout::Planar});
      x = out;
    }
  }
  // Heads on the NCHW-flattened [256,2,3] features.
  auto head = [&](const std::array<rt::ops::LinearWeights, 3>& fc, const Tensor& out, const std::string& name) {
    Tensor a = program_.intermediate({1, fc[0].out, 1, 1}, name + ".0");
    Tensor b = program_.intermediate({1, fc[1].out, 1, 1}, name + ".1");
    rt::ops::linear(program_, name + ".0", x, fc[0], a, {rt::ops::Activation::ReLU});
    rt::ops::linear(program_, name + ".1", a, fc[1], b, {rt::ops::Activation::ReLU});
    rt::ops::linear(program_, name + ".2", b, fc[2], out);
    nn_.count_macs(double(fc[0].in) * fc[0].out + double(fc[1].in) * fc[1].out + double(fc[2].in) * fc[2].out);
  };
  head(trans_, raw.channels(0, 3), tag + ".voflow_trans");
  head(rot_, raw.channels(3, 3), tag + ".voflow_rot");
  if (macs_per_pass_ == 0) macs_per_pass_ = nn_.macs() - macs_before;
}

std::vector<float> PoseNet::scale_motion(const std::vector<float>& raw) {
  if (raw.size() != 6) throw rt::RuntimeError("pose output must have 6 values, got " + std::to_string(raw.size()));
  std::vector<float> m(6);
  for (int i = 0; i < 6; ++i) m[i] = raw[i] * kPoseNorm[i];
  return m;
}

}  // namespace dytanvo
