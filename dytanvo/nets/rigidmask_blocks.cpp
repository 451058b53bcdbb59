#include "dytanvo/nets/rigidmask_blocks.h"

#include <algorithm>

#include "dytanvo/nn/layer_weights.h"
#include "runtime/ops/eltwise.h"
#include "runtime/ops/pool.h"
#include "runtime/ops/resize.h"

namespace dytanvo {
namespace {

using rt::Shape;
using rt::Tensor;

int ceil_half(int n) { return (n + 1) / 2; }

// pyramidPooling's windows (§2.1): q = trunc(linspace(1, m, 3)), m = floor(min(h, w) / 2),
// kernel (trunc(h / q), trunc(w / q)), finest first.
std::array<std::array<int, 2>, 3> pooling_kernels(int h, int w) {
  const int m = std::min(h, w) / 2;
  const std::array<int, 3> q{1, int((1.0 + m) / 2.0), m};
  std::array<std::array<int, 2>, 3> k{};
  for (int i = 0; i < 3; ++i) k[2 - i] = {int(double(h) / q[i]), int(double(w) / q[i])};
  return k;
}

}  // namespace

void rigidmask_bilinear(rt::Program& p, const std::string& name, const Tensor& x, const Tensor& out, float multiply,
                        const Tensor* add) {
  rt::ops::ResizeOptions o;
  o.multiply = multiply;
  rt::ops::resize(p, name, x, out, o, add);
}

ConvLayer RigidmaskBlocks::cbr(const std::string& key, int out_h, int out_w, int stride, const char* unit) {
  const std::string u = key + "." + unit;
  const auto& w = weight_of_rank(store_, u + ".0", 4);
  const int pad = int(w.shape[2]) / 2;
  return nn_.convs().load_with_batchnorm(store_, u + ".0", u + ".1", out_h, out_w, stride, pad);
}

ConvLayer RigidmaskBlocks::vc(const std::string& key, int out_h, int out_w, int dilation) {
  return nn_.convs().load_with_batchnorm(store_, key + ".0", key + ".1", out_h, out_w, 1, dilation, dilation);
}

// Every residual block of SegNet has stride 2, so a strided 1x1 shortcut.
RigidmaskBlocks::ResBlock RigidmaskBlocks::res_block(const std::string& key, int out_h, int out_w) {
  return {cbr(key + ".convbnrelu1", out_h, out_w, 2), cbr(key + ".convbn2", out_h, out_w, 1, "cb_unit"),
          nn_.convs().load_with_batchnorm(store_, key + ".downsample.0", key + ".downsample.1", out_h, out_w, 2, 0)};
}

RigidmaskBlocks::PyramidPooling RigidmaskBlocks::pyramid_pooling(const std::string& key, int h, int w) {
  PyramidPooling pp;
  pp.kernels = pooling_kernels(h, w);
  for (int i = 0; i < 3; ++i) {
    const auto [kh, kw] = pp.kernels[i];
    pp.paths[i] = cbr(key + ".path_module_list." + std::to_string(i), h / kh, w / kw);
  }
  return pp;
}

RigidmaskBlocks::BfModule RigidmaskBlocks::bf_module(const std::string& key, int h, int w, bool feat) {
  BfModule m;
  m.h[0] = h;
  m.w[0] = w;
  for (int s = 1; s < 5; ++s) m.h[s] = ceil_half(m.h[s - 1]), m.w[s] = ceil_half(m.w[s - 1]);
  m.proj = cbr(key + ".proj", h, w);
  m.res3 = res_block(key + ".res_block3.0", m.h[1], m.w[1]);
  m.res5 = res_block(key + ".res_block5.0", m.h[2], m.w[2]);
  m.res6 = res_block(key + ".res_block6.0", m.h[3], m.w[3]);
  m.res7 = res_block(key + ".res_block7.0", m.h[4], m.w[4]);
  m.pyramid = pyramid_pooling(key + ".pyramid_pooling", m.h[4], m.w[4]);
  m.up6 = cbr(key + ".upconv6", m.h[3], m.w[3]);
  m.iconv5 = cbr(key + ".iconv5", m.h[3], m.w[3]);
  m.up5 = cbr(key + ".upconv5", m.h[2], m.w[2]);
  m.iconv4 = cbr(key + ".iconv4", m.h[2], m.w[2]);
  m.up4 = cbr(key + ".upconv4", m.h[1], m.w[1]);
  m.iconv3 = cbr(key + ".iconv3", m.h[1], m.w[1]);
  m.up3 = cbr(key + ".upconv3", h, w);
  m.iconv2 = cbr(key + (feat ? ".iconv2" : ".iconv2.0"), h, w);
  m.pred = nn_.convs().load(store_, key + (feat ? ".proj2" : ".iconv2.1"), h, w);
  return m;
}

void RigidmaskBlocks::conv(const std::string& name, const Tensor& x, const ConvLayer& layer, const Tensor& out,
                           bool leaky, const Tensor* residual) {
  const rt::ops::Epilogue e = leaky ? rt::ops::Epilogue{rt::ops::Activation::LeakyReLU, kRigidmaskSlope}
                                    : rt::ops::Epilogue{};
  nn_.conv(name, x, layer, out, e, residual);
}

// residualBlock: LReLU(CB(CBR(x)) + shortcut), the shortcut a strided 1x1 conv + BN.
void RigidmaskBlocks::res_block(const ResBlock& b, const Tensor& x, const Tensor& out, const std::string& name) {
  rt::Program& p = nn_.program();
  const Shape s = out.shape();
  Tensor y1 = p.intermediate(s, name + ".convbnrelu1");
  conv(name + ".convbnrelu1", x, b.conv1, y1, true);
  Tensor shortcut = p.intermediate(s, name + ".downsample");
  conv(name + ".downsample", x, b.downsample, shortcut, false);
  conv(name + ".convbn2", y1, b.conv2, out, true, &shortcut);
}

// LReLU((x + sum_i BL(CBR_i(avgpool_i(x))) / 3) / 2), accumulated in path order (§2.1).
void RigidmaskBlocks::pyramid(const PyramidPooling& pp, const Tensor& x, const Tensor& out, const std::string& name) {
  rt::Program& p = nn_.program();
  const Shape s = x.shape();
  Tensor acc = x;
  for (int i = 0; i < 3; ++i) {
    const auto [kh, kw] = pp.kernels[i];
    const std::string n = name + ".path" + std::to_string(i);
    const Shape ps{s.n, s.c, s.h / kh, s.w / kw};
    Tensor pooled = p.intermediate(ps, n + ".pool"), path = p.intermediate(ps, n);
    rt::ops::pool(p, n + ".pool", rt::ops::PoolMode::Avg, x, pooled, {kh, kw, kh, kw, 0, 0});
    conv(n, pooled, pp.paths[i], path, true);
    Tensor sum = p.intermediate(s, n + ".sum");
    rigidmask_bilinear(p, n + ".up", path, sum, float(1.0 / 3.0), &acc);
    acc = sum;
  }
  rt::ops::eltwise(p, name + ".out", rt::ops::EltwiseOp::ScaleLeakyReLU, acc, out, nullptr, 0.5f, kRigidmaskSlope);
}

// upconvK: CBR on the bilinear resize of the coarser map to the skip's size (`out`'s).
void RigidmaskBlocks::upconv(const ConvLayer& layer, const Tensor& coarse, const Tensor& out, const std::string& name) {
  Tensor up = nn_.program().intermediate({coarse.n(), coarse.c(), out.h(), out.w()}, name + ".resize");
  rigidmask_bilinear(nn_.program(), name + ".resize", coarse, up);
  conv(name, up, layer, out, true);
}

// bfmodule (§4.1): an encoder of four strided residual blocks and pyramid pooling, a decoder of
// upconv + iconv pairs, and the prediction conv.
void RigidmaskBlocks::bf_module(const BfModule& m, const Tensor& x, const Tensor& out, const std::string& name) {
  rt::Program& p = nn_.program();
  auto make = [&](int c, int s, const std::string& n) { return p.intermediate({1, c, m.h[s], m.w[s]}, name + "." + n); };
  Tensor cat2 = make(96, 0, "cat2"), cat3 = make(96, 1, "cat3"), cat4 = make(96, 2, "cat4"), cat5 = make(128, 3, "cat5");
  Tensor proj = cat2.channels(0, 64), r3 = cat3.channels(0, 64), r4 = cat4.channels(0, 64), r5 = cat5.channels(0, 64);
  conv(name + ".proj", x, m.proj, proj, true);
  res_block(m.res3, proj, r3, name + ".res_block3");
  res_block(m.res5, r3, r4, name + ".res_block5");
  res_block(m.res6, r4, r5, name + ".res_block6");
  Tensor r6 = make(128, 4, "res_block7"), r6p = make(128, 4, "pyramid_pooling");
  res_block(m.res7, r5, r6, name + ".res_block7");
  pyramid(m.pyramid, r6, r6p, name + ".pyramid_pooling");
  Tensor i5 = make(64, 3, "iconv5"), i4 = make(64, 2, "iconv4"), i3 = make(64, 1, "iconv3"), i2 = make(64, 0, "iconv2");
  upconv(m.up6, r6p, cat5.channels(64, 64), name + ".upconv6");
  conv(name + ".iconv5", cat5, m.iconv5, i5, true);
  upconv(m.up5, i5, cat4.channels(64, 32), name + ".upconv5");
  conv(name + ".iconv4", cat4, m.iconv4, i4, true);
  upconv(m.up4, i4, cat3.channels(64, 32), name + ".upconv4");
  conv(name + ".iconv3", cat3, m.iconv3, i3, true);
  upconv(m.up3, i3, cat2.channels(64, 32), name + ".upconv3");
  conv(name + ".iconv2", cat2, m.iconv2, i2, true);
  conv(name + ".pred", i2, m.pred, out, false);
}

}  // namespace dytanvo
