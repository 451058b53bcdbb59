#include "dytanvo/nn/conv_planner.h"

#include <algorithm>

#include "runtime/context.h"
#include "runtime/error.h"
#include "runtime/ops/conv2d.h"

namespace dytanvo {
namespace {

// F(6x6,3x3) instead of F(4x4,3x3) for layers that read a shared input transform (a dense
// block's), or that transform their own with the positions interleaved in sets (CPU drivers), where
// its GEMM does less work: 64 products per 36 outputs instead of 36 per 16, counted over the tiles
// the GEMM's lanes compute (idle ones included), and enough less to pay for its costlier 8x8
// transforms (Tuning::f6_max_lane_work; docs/kernels.md, "Winograd tiles").
bool f6_pays(const rt::Context& ctx, int out_h, int out_w, int dilation) {
  auto lane_products = [&](int tile) { return double(rt::ops::winograd_lane_products(ctx, out_h, out_w, dilation, tile)); };
  return lane_products(6) <= ctx.tuning().f6_max_lane_work * lane_products(4);
}

// F(6x6,3x3) stores 64 transformed values per weight where F(4x4,3x3) stores 36. On a small map
// with many outputs those 28 extra per weight outweigh the layer's whole transformed input (64 per
// channel and tile), and the GEMM saves little there: MiDaS's 28x36 layers at 448x576, where
// layer3_rn would hold 28 MiB more weights for 7.5 MiB of input. Such layers keep F(4x4) where the
// extra is 6 MiB or more; smaller layers keep F(6x6), as measured, since moving them saves little
// and changes their rounding (the SegNet loop's parity is that sensitive; docs/perf-log.md, s23).
bool f6_weights_dominate(const rt::Context& ctx, int out_h, int out_w, int dilation, int cin, int cout,
                         rt::Element storage) {
  constexpr double kMinExtraBytes = 6 << 20;
  const double extra_per_input = 28.0 * cout;
  const double extra_bytes = extra_per_input * cin * rt::element_bytes(storage);
  return extra_bytes >= kMinExtraBytes &&
         extra_per_input > double(rt::ops::winograd_lane_products(ctx, out_h, out_w, dilation, 6));
}
}  // namespace

ConvPlanner::ConvPlanner(rt::Program& program)
    : program_(program),
      winograd_enabled_(program.context().tuning().winograd),
      forced_tile_(program.context().tuning().forced_winograd_tile),
      position_group_(rt::ops::winograd_position_group(program.context())) {}

ConvLayer ConvPlanner::load(const weights::WeightStore& store, const std::string& key, int out_h, int out_w, int stride,
                            int pad, int dilation) {
  return load_choosing(read_conv(store, key), out_h, out_w, stride, pad, dilation, false);
}

ConvLayer ConvPlanner::load_with_batchnorm(const weights::WeightStore& store, const std::string& conv_key,
                                           const std::string& bn_key, int out_h, int out_w, int stride, int pad,
                                           int dilation, int groups) {
  const HostConv conv = read_conv(store, conv_key, groups);
  return load(fold_batchnorm(conv, read_batchnorm(store, bn_key, conv.cout)), out_h, out_w, stride, pad, dilation);
}

ConvLayer ConvPlanner::load(const HostConv& conv, int out_h, int out_w, int stride, int pad, int dilation) {
  return load_choosing(conv, out_h, out_w, stride, pad, dilation, false);
}

ConvLayer ConvPlanner::load_shared(const weights::WeightStore& store, const std::string& key, int out_h, int out_w,
                                   int dilation) {
  return load_choosing(read_conv(store, key), out_h, out_w, 1, dilation, dilation, true);
}

ConvLayer ConvPlanner::load_choosing(const HostConv& conv, int out_h, int out_w, int stride, int pad, int dilation,
                                     bool shared_input) {
  const rt::ops::Conv2dGeometry g{conv.kh, conv.kw, stride, stride, pad, pad, dilation, dilation, conv.groups};
  const rt::Context& ctx = program_.context();
  int tile = winograd_enabled_ && rt::ops::winograd_applies(g)
                 ? ctx.tuning().winograd_tile(conv.cin_per_group, conv.cout, out_h * out_w,
                                              program_.storage() == rt::Element::F16)
                 : 0;
  if ((shared_input || position_group_ > 1) && tile == 4 && f6_pays(ctx, out_h, out_w, dilation) &&
      (shared_input ||
       !f6_weights_dominate(ctx, out_h, out_w, dilation, conv.cin_per_group, conv.cout, program_.storage())))
    tile = 6;
  if (tile && forced_tile_) tile = forced_tile_;
  return load_with_tile(conv, out_h, out_w, g, tile);
}

rt::ops::Conv2dGeometry ConvPlanner::geometry_like(const ConvLayer& peer) {
  const int dilation = peer.winograd ? peer.winograd->dilation : 1;
  return rt::ops::Conv2dGeometry::square(3, 1, dilation, dilation);
}

ConvLayer ConvPlanner::load_like(const weights::WeightStore& store, const std::string& key, int out_h, int out_w,
                                 const ConvLayer& peer) {
  return load_with_tile(read_conv(store, key), out_h, out_w, geometry_like(peer), tile_like(peer));
}

ConvLayer ConvPlanner::load_upsampler_like(const weights::WeightStore& store, const std::string& key, int in_h, int in_w,
                                          const ConvLayer& peer) {
  const HostConv w = read_conv(store, key);  // [in, out, 4, 4]: read as [cout, cin, kh, kw] names it
  if (w.kh != 4 || w.kw != 4)
    throw weights::WeightError(store.source_name() + ": '" + key + ".weight' has shape [" + std::to_string(w.cout) + "," +
                               std::to_string(w.cin_per_group) + "," + std::to_string(w.kh) + "," + std::to_string(w.kw) +
                               "], expected a 4x4 transposed-convolution kernel [in, out, 4, 4]");
  const int cin = w.cout, cout = w.cin_per_group;
  // Output row 2y + py takes input rows y + r - 1 through kernel row py + 3 - 2r (r = 0, 1, 2;
  // kept where 0..3), and likewise for columns.
  std::vector<float> phases(size_t(4) * cout * cin * 9, 0.0f);
  for (int o = 0; o < cout; ++o)
    for (int py = 0; py < 2; ++py)
      for (int px = 0; px < 2; ++px)
        for (int ci = 0; ci < cin; ++ci)
          for (int r = 0; r < 3; ++r)
            for (int s = 0; s < 3; ++s) {
              const int ky = py + 3 - 2 * r, kx = px + 3 - 2 * s;
              if (ky < 0 || ky > 3 || kx < 0 || kx > 3) continue;
              const size_t out_channel = size_t(o) * 4 + py * 2 + px;
              phases[((out_channel * cin + ci) * 3 + r) * 3 + s] = w.weight[((size_t(ci) * cout + o) * 4 + ky) * 4 + kx];
            }
  HostConv conv{key, 4 * cout, cin, 3, 3, std::move(phases), {}};
  for (float b : w.bias) conv.bias.insert(conv.bias.end(), 4, b);
  return load_with_tile(conv, in_h, in_w, geometry_like(peer), tile_like(peer));
}

ConvLayer ConvPlanner::load_direct(const HostConv& conv, int stride, int pad, int dilation) {
  rt::ops::Conv2dGeometry g{conv.kh, conv.kw, stride, stride, pad, pad, dilation, dilation, conv.groups};
  return load_with_tile(conv, 0, 0, g, 0);
}

ConvLayer ConvPlanner::load_with_tile(const HostConv& conv, int out_h, int out_w, const rt::ops::Conv2dGeometry& g,
                                      int tile) {
  const std::string& key = conv.key;
  const std::span<const float> weight = conv.weight, bias = conv.bias;
  ConvLayer layer;
  layer.cout = conv.cout;
  layer.cin = conv.cin();
  if (tile) {
    const int chunk = rt::ops::winograd_chunk_channels(out_h, out_w, layer.cin, g.dil_h, tile,
                                                       rt::ops::kWinogradMaxChunkBytes / rt::element_bytes(program_.storage()));
    layer.winograd = rt::ops::winograd_weights(program_, key, weight, bias, layer.cout, layer.cin, chunk, g.dil_h, tile);
    scratch_size_.cover(rt::ops::winograd_scratch_size(*layer.winograd, out_h, out_w));
  } else {
    layer.direct = rt::ops::conv2d_weights(program_, key, weight, bias, layer.cout, layer.cin, g);
  }
  return layer;
}

void ConvPlanner::record(const std::string& name, const rt::Tensor& x, const ConvLayer& layer, const rt::Tensor& out,
                        rt::ops::Epilogue epilogue, const rt::Tensor* residual, const rt::ops::WinogradLayout& layout) {
  using rt::ops::ChannelLayout;
  if (layer.direct) {  // channel-quad inputs where unpadded (conv2d refuses the rest)
    rt::ops::Conv2dLayout direct_layout;
    direct_layout.input = layout.input;
    direct_layout.output = layout.output;
    return rt::ops::conv2d(program_, name, x, *layer.direct, out, epilogue, residual, direct_layout);
  }
  // One scratch for all the program's networks: each planner keeps nothing in it between the
  // dispatch sequences it records (segments end with a global barrier; within one, the hazard
  // tracker orders the networks' uses).
  if (!scratch_) scratch_ = rt::ops::shared_winograd_scratch(program_, scratch_size_, position_group_);
  if (sharing_ && layout.input == ChannelLayout::Planar) {  // the shared source is planar
    if (record_shared(name, x, *layer.winograd, out, epilogue, residual, layout.output)) return;
    sharing_->input.reset();  // the scratch is about to hold another transform
  }
  rt::ops::conv2d_winograd(program_, name, x, *layer.winograd, out, *scratch_, epilogue, residual, layout);
}

rt::ops::ChannelLayout ConvPlanner::handover(const ConvLayer& producer, const ConvLayer& consumer) const {
  const bool single_stores = producer.direct || producer.winograd->dilation > 1;
  const bool quads_pay = single_stores || rt::ops::wide_stores(program_);
  return consumer.winograd && quads_pay && producer.cout % 4 == 0 ? rt::ops::ChannelLayout::ChannelQuads
                                                                    : rt::ops::ChannelLayout::Planar;
}

void ConvPlanner::share_input_transform(const rt::Tensor& source, int begin) {
  sharing_ = InputSharing{source, begin, std::nullopt, source.c()};
}

bool ConvPlanner::record_shared(const std::string& name, const rt::Tensor& x, const rt::ops::WinogradWeights& w,
                               const rt::Tensor& out, rt::ops::Epilogue epilogue, const rt::Tensor* residual,
                               rt::ops::ChannelLayout output) {
  InputSharing& s = *sharing_;
  if (!s.input || s.input->tile != w.tile || s.input->dilation != w.dilation) {
    s.input = rt::ops::winograd_input(s.source, s.begin, w.tile, w.dilation, *scratch_);
    s.transformed_from = s.source.c();
    if (!s.input) return false;
  }
  int first = 0;
  if (!rt::ops::winograd_input_serves(*s.input, x, w, first)) return false;
  if (first < s.transformed_from) {
    rt::ops::winograd_transform(program_, name + ".winograd_in", *s.input, first, s.transformed_from - first);
    s.transformed_from = first;
  }
  rt::ops::conv2d_winograd_transformed(program_, name, *s.input, first, w, out, *scratch_, epilogue, residual, output);
  return true;
}

double ConvPlanner::macs(const rt::Shape& input, const ConvLayer& layer) const {
  if (layer.direct) return rt::ops::conv2d_macs(input, *layer.direct);
  return double(input.h) * input.w * layer.cout * layer.cin * 9;  // the direct count, for comparable GFLOP/s
}

rt::ops::ConvTranspose2dWeights load_deconv(rt::Program& program, const weights::WeightStore& store,
                                            const std::string& key, int stride, int pad) {
  const auto& w = weight_of_rank(store, key, 4);
  const int cin = int(w.shape[0]), cout = int(w.shape[1]);
  auto g = rt::ops::ConvTranspose2dGeometry::square(int(w.shape[2]), stride, pad);
  return rt::ops::conv_transpose2d_weights(program, key, w.data, optional_bias(store, key), cin, cout, g);
}

rt::ops::LinearWeights load_linear(rt::Program& program, const weights::WeightStore& store, const std::string& key) {
  const auto& w = weight_of_rank(store, key, 2);
  return rt::ops::linear_weights(program, key, w.data, optional_bias(store, key), int(w.shape[0]), int(w.shape[1]));
}

}  // namespace dytanvo
