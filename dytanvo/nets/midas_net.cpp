#include "dytanvo/nets/midas_net.h"

#include <limits>

#include "dytanvo/manifests/manifests.h"
#include "runtime/context.h"
#include "runtime/error.h"
#include "runtime/ops/eltwise.h"
#include "runtime/ops/pool.h"
#include "runtime/ops/resize.h"

namespace dytanvo {
namespace {

using rt::Shape;
using rt::Tensor;

// The encoder stages (spec/midas.md §3.1): key prefix, bottlenecks, planes; width = output
// channels = 4 planes (32 groups of 8 planes / 64 channels each), stride 2 from the second stage.
struct Stage {
  const char* prefix;
  int blocks, planes, cin;
};
constexpr Stage kStages[4] = {{"pretrained.layer1.4", 3, 64, 64},
                              {"pretrained.layer2", 4, 128, 256},
                              {"pretrained.layer3", 23, 256, 512},
                              {"pretrained.layer4", 3, 512, 1024}};
constexpr int kGroups = 32;
constexpr int kFeatures = 256;  // the decoder's width

int stage_scale(int s) { return 4 << s; }  // layer_(s+1) is at 1/4, 1/8, 1/16, 1/32

rt::ops::Epilogue relu_if(bool relu) { return {relu ? rt::ops::Activation::ReLU : rt::ops::Activation::None}; }

void relu(rt::Program& p, const std::string& name, const Tensor& x, const Tensor& out) {
  rt::ops::clamp(p, name, x, 0.0f, std::numeric_limits<float>::infinity(), out);
}

// x2 bilinear (F.interpolate scale_factor=2).
void upsample2(rt::Program& p, const std::string& name, const Tensor& x, const Tensor& out, bool align_corners) {
  rt::ops::ResizeOptions o;
  o.align_corners = align_corners;
  o.scale_h = o.scale_w = 2.0;
  rt::ops::resize(p, name, x, out, o);
}

// Input channels [c0, c0 + n) of `conv`, with its bias only where `bias`.
HostConv channel_share(const HostConv& conv, int c0, int n, bool bias) {
  HostConv part = conv;
  part.key = conv.key + ".in" + std::to_string(c0);
  part.cin_per_group = n;
  part.weight.clear();
  const size_t taps = size_t(conv.kh) * conv.kw;
  for (int o = 0; o < conv.cout; ++o) {
    const float* row = conv.weight.data() + (size_t(o) * conv.cin_per_group + c0) * taps;
    part.weight.insert(part.weight.end(), row, row + size_t(n) * taps);
  }
  if (!bias) part.bias.clear();
  return part;
}

}  // namespace

void MidasNet::check_size(int h, int w) {
  if (h <= 0 || w <= 0 || h % 32 != 0 || w % 32 != 0)
    throw rt::RuntimeError("MiDaS input " + std::to_string(h) + "x" + std::to_string(w) +
                           " is invalid: height and width must be positive multiples of 32");
}

MidasNet::MidasNet(rt::Program& program, const weights::WeightStore& store, int h, int w, bool keep_intermediates,
                   uint64_t head_chunk_bytes)
    : program_(program), h_(h), w_(w), nn_(program, keep_intermediates) {
  check_size(h, w);
  manifests::check_network(store, manifests::midas(), "MiDaS v2.1 depth network");
  ConvPlanner& convs = nn_.convs();
  stem_ = convs.load_with_batchnorm(store, "pretrained.layer1.0", "pretrained.layer1.1", h / 2, w / 2, 2, 3);
  for (int s = 0; s < 4; ++s) {
    const Stage& st = kStages[s];
    const int oh = h / stage_scale(s), ow = w / stage_scale(s);
    for (int b = 0; b < st.blocks; ++b) {
      const std::string p = std::string(st.prefix) + "." + std::to_string(b);
      Bottleneck blk;
      blk.stride = s > 0 && b == 0 ? 2 : 1;
      const int ih = oh * blk.stride, iw = ow * blk.stride;
      blk.conv1 = convs.load_with_batchnorm(store, p + ".conv1", p + ".bn1", ih, iw, 1, 0);
      blk.conv2 = convs.load_with_batchnorm(store, p + ".conv2", p + ".bn2", oh, ow, blk.stride, 1, 1, kGroups);
      blk.conv3 = convs.load_with_batchnorm(store, p + ".conv3", p + ".bn3", oh, ow, 1, 0);
      if (b == 0)
        blk.downsample = convs.load_with_batchnorm(store, p + ".downsample.0", p + ".downsample.1", oh, ow, blk.stride, 0);
      stages_[s].push_back(std::move(blk));
    }
    rn_[s] = convs.load(store, "scratch.layer" + std::to_string(s + 1) + "_rn", oh, ow);
  }
  for (int r = 0; r < 4; ++r) {
    // refinenet(r+1) works at the size of layer_(r+1).
    const int oh = h / stage_scale(r), ow = w / stage_scale(r);
    const std::string p = "scratch.refinenet" + std::to_string(r + 1);
    auto unit = [&](int u) {
      const std::string k = p + ".resConfUnit" + std::to_string(u);
      return ResidualUnit{convs.load(store, k + ".conv1", oh, ow), convs.load(store, k + ".conv2", oh, ow)};
    };
    if (r < 3) fusions_[r].unit1 = unit(1);
    fusions_[r].unit2 = unit(2);
  }
  for (int s = 0; s < 4; ++s) stage_quads_[s] = rn_[s].winograd.has_value();
  head_[0] = convs.load(store, "scratch.output_conv.0", h / 2, w / 2);
  load_head_conv2(store, h, w, head_chunk_bytes ? head_chunk_bytes : program.context().info().max_storage_buffer_range / 4);
  head_[1] = convs.load(store, "scratch.output_conv.4", h, w, 1, 0);
  input_ = program.persistent({1, 3, h, w}, "midas_input");
  nn_.keep("input", input_);
}

void MidasNet::load_head_conv2(const weights::WeightStore& store, int h, int w, uint64_t chunk_bytes) {
  const HostConv conv = read_conv(store, "scratch.output_conv.2");
  const uint64_t channel_bytes = uint64_t(h) * w * rt::element_bytes(program_.storage());
  int chunk = conv.cin_per_group;
  while (chunk > 1 && uint64_t(chunk) * channel_bytes > chunk_bytes) chunk /= 2;
  head_chunk_channels_ = chunk;
  for (int c0 = 0; c0 < conv.cin_per_group; c0 += chunk)
    head_conv2_.push_back(nn_.convs().load(chunk == conv.cin_per_group ? conv : channel_share(conv, c0, chunk, c0 == 0), h, w));
}

// The tensors carry their layouts (a residual's is the output's).
void MidasNet::conv(const std::string& name, const Tensor& x, const ConvLayer& layer, const Tensor& out, bool relu,
                    const Tensor* residual) {
  nn_.conv(name, x, layer, out, relu_if(relu), residual, {x.layout(), out.layout()});
}

// out = ReLU(BN3(conv3(ReLU(BN2(conv2(ReLU(BN1(conv1(x))))))) + identity), BN folded; the add
// and the ReLU are conv3's epilogue.
// In a stage_quads_ stage everything but conv1's output (the padded grouped conv2 reads planar
// inputs) is in channel quads: the 1x1 layers then fetch 4 channels of a pixel per texel.
void MidasNet::bottleneck(const Bottleneck& b, const Tensor& x, int width, const Tensor& y, const std::string& name) {
  const Shape in = x.shape(), out = y.shape();
  const auto layout = y.layout();
  Tensor identity = x;
  if (b.downsample) {
    identity = program_.intermediate(out, name + ".downsample").with_layout(layout);
    conv(name + ".downsample", x, *b.downsample, identity, false);
  }
  Tensor y1 = program_.intermediate({1, width, in.h, in.w}, name + ".conv1");
  conv(name + ".conv1", x, b.conv1, y1, true);
  Tensor y2 = program_.intermediate({1, width, out.h, out.w}, name + ".conv2").with_layout(layout);
  conv(name + ".conv2", y1, b.conv2, y2, true);
  conv(name + ".conv3", y2, b.conv3, y, true, &identity);
}

Tensor MidasNet::encoder_stage(int s, Tensor x, const std::string& tag) {
  const Stage& st = kStages[s];
  for (int b = 0; b < st.blocks; ++b) {
    const std::string name = tag + "." + st.prefix + "." + std::to_string(b);
    const int stride = stages_[s][b].stride;
    const Shape out{1, 4 * st.planes, x.h() / stride, x.w() / stride};
    const auto layout = stage_quads_[s] ? rt::ops::ChannelLayout::ChannelQuads : rt::ops::ChannelLayout::Planar;
    Tensor y = b + 1 == st.blocks ? nn_.make(out, "layer_" + std::to_string(s + 1), layout)
                                  : program_.intermediate(out, name + ".out").with_layout(layout);
    bottleneck(stages_[s][b], x, 4 * st.planes, y, name);
    x = y;
  }
  return x;
}

// RCU(x) = conv2(ReLU(conv1(ReLU(x)))) + ReLU(x): the first ReLU is in place in the reference, so
// the skip adds the rectified input (spec/midas.md §3.2, quirk 1).
void MidasNet::residual_unit(const ResidualUnit& u, const Tensor& x, const Tensor& out, const std::string& name) {
  Tensor rx = program_.intermediate(x.shape(), name + ".relu");
  relu(program_, name + ".relu", x, rx);
  Tensor t = program_.intermediate(x.shape(), name + ".conv1");
  conv(name + ".conv1", rx, u.conv1, t, true);
  conv(name + ".conv2", t, u.conv2, out, false, &rx);
}

// FFB(coarser, skip) = BLac(RCU2(coarser + RCU1(skip)), x2); refinenet4 has no coarser input:
// FFB(skip) = BLac(RCU2(skip), x2).
Tensor MidasNet::fusion(int r, const Tensor* coarser, const Tensor& skip, const std::string& tag) {
  const std::string name = tag + ".refinenet" + std::to_string(r + 1);
  const Fusion& f = fusions_[r];
  Tensor o = skip;
  if (coarser) {
    Tensor u = program_.intermediate(skip.shape(), name + ".resConfUnit1.out");
    residual_unit(*f.unit1, skip, u, name + ".resConfUnit1");
    o = program_.intermediate(skip.shape(), name + ".sum");
    rt::ops::add(program_, name + ".sum", *coarser, u, o);
  }
  Tensor v = r == 3 ? nn_.make(o.shape(), "rcu_4_2") : program_.intermediate(o.shape(), name + ".resConfUnit2.out");
  residual_unit(f.unit2, o, v, name + ".resConfUnit2");
  const Shape s = v.shape();
  Tensor path = nn_.make({1, s.c, 2 * s.h, 2 * s.w}, "path_" + std::to_string(r + 1));
  upsample2(program_, name + ".upsample", v, path, true);
  return path;
}

void MidasNet::begin_stage(const std::string& name) {
  if (nn_.keeping()) stage_segments_.push_back(program_.begin_segment(name));
}

void MidasNet::record(const Tensor& out, const std::string& tag) {
  rt::expect_shape("MiDaS", "output", out, {1, 1, h_, w_});
  begin_stage(tag + ".layer1");
  Tensor stem = program_.intermediate({1, 64, h_ / 2, w_ / 2}, tag + ".stem");
  conv(tag + ".stem", input_, stem_, stem, true);
  Tensor x = program_.intermediate({1, 64, h_ / 4, w_ / 4}, tag + ".maxpool");
  rt::ops::pool(program_, tag + ".maxpool", rt::ops::PoolMode::Max, stem, x, rt::ops::PoolGeometry::square(3, 2, 1));
  std::array<Tensor, 4> rn;
  for (int s = 0; s < 4; ++s) {
    if (s > 0) begin_stage(tag + ".layer" + std::to_string(s + 1));
    x = encoder_stage(s, x, tag);
    const Shape ls = x.shape();
    rn[s] = nn_.make({1, kFeatures, ls.h, ls.w}, "layer_" + std::to_string(s + 1) + "_rn");
    conv(tag + ".layer" + std::to_string(s + 1) + "_rn", x, rn_[s], rn[s], false);
  }
  begin_stage(tag + ".refinenet4");
  Tensor path = fusion(3, nullptr, rn[3], tag);
  for (int r = 2; r >= 0; --r) {
    begin_stage(tag + ".refinenet" + std::to_string(r + 1));
    path = fusion(r, &path, rn[r], tag);
  }
  begin_stage(tag + ".head");
  record_head(path, out, tag);
}

// output_conv: conv 0 at half size, then x2 (align_corners False) and conv 2 + ReLU chunk by
// chunk of channels (each chunk's products added to the earlier chunks' as conv 2's residual),
// then conv 4 + ReLU.
void MidasNet::record_head(const Tensor& path_1, const Tensor& out, const std::string& tag) {
  const int h2 = h_ / 2, w2 = w_ / 2, c = head_[0].cout;
  Tensor h0 = nn_.make({1, c, h2, w2}, "head_0");
  conv(tag + ".output_conv.0", path_1, head_[0], h0, false);
  const int n = head_chunk_channels_;
  const bool whole = n == c;
  Tensor up = whole ? nn_.make({1, c, h_, w_}, "head_1") : program_.dedicated({1, n, h_, w_}, tag + ".head_1_chunk");
  Tensor partial;
  for (size_t k = 0; k < head_conv2_.size(); ++k) {
    const std::string name = tag + ".output_conv.2" + (whole ? "" : ".in" + std::to_string(k * n));
    upsample2(program_, name + ".upsample", whole ? h0 : h0.channels(int(k) * n, n), up, false);
    const bool last = k + 1 == head_conv2_.size();
    Tensor sum = last ? nn_.make({1, head_conv2_[k].cout, h_, w_}, "head_2")
                      : program_.intermediate({1, head_conv2_[k].cout, h_, w_}, name + ".sum");
    conv(name, up, head_conv2_[k], sum, last, partial.valid() ? &partial : nullptr);
    partial = sum;
  }
  conv(tag + ".output_conv.4", partial, head_[1], out, true);
  nn_.keep("out", out);
}

}  // namespace dytanvo
