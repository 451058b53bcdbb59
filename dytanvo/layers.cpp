#include "dytanvo/layers.h"

#include <algorithm>
#include <cstdlib>

#include "runtime/context.h"
#include "runtime/error.h"
#include "runtime/ops/variants.h"

namespace dytanvo {
namespace {

std::span<const float> optional_bias(const weights::WeightStore& store, const std::string& key) {
  const auto* b = store.find(key + ".bias");
  return b ? b->data : std::span<const float>{};
}

const weights::WeightEntry& weight_of_rank(const weights::WeightStore& store, const std::string& key, size_t rank) {
  const auto& w = store.at(key + ".weight");
  if (w.shape.size() != rank)
    throw weights::WeightError(store.source_name() + ": '" + w.name + "' has shape " + weights::shape_to_string(w.shape) +
                               ", expected rank " + std::to_string(rank));
  return w;
}

}  // namespace

rt::ops::Conv2dWeights load_conv(rt::Program& program, const weights::WeightStore& store, const std::string& key,
                                 int stride, int pad, int dilation) {
  const auto& w = weight_of_rank(store, key, 4);
  const int cout = int(w.shape[0]), cin = int(w.shape[1]), kh = int(w.shape[2]), kw = int(w.shape[3]);
  rt::ops::Conv2dGeometry g{kh, kw, stride, stride, pad, pad, dilation, dilation, 1};
  return rt::ops::conv2d_weights(program, key, w.data, optional_bias(store, key), cout, cin, g);
}

namespace {
bool winograd_wanted(const rt::Context& ctx) {
  const char* env = std::getenv("DYTANVO_WINOGRAD");
  if (env && *env) return std::string(env) != "0";
  return ctx.info().is_cpu();  // measured there; GPUs keep the direct kernel until measured
}

// DYTANVO_WINOGRAD_TILE=2, 4 or 6 forces that tile wherever Winograd is chosen; 0: per layer.
int forced_winograd_tile() {
  const char* env = std::getenv("DYTANVO_WINOGRAD_TILE");
  if (!env || !*env) return 0;
  const std::string v(env);
  if (v == "2" || v == "4" || v == "6") return std::stoi(v);
  throw rt::RuntimeError("DYTANVO_WINOGRAD_TILE must be 2, 4 or 6, not '" + v + "'");
}

// The Winograd output tile for a 3x3 stride-1 layer, or 0 for the direct kernel. Measured per
// PWC-Net layer with dytanvo-conv-bench on lavapipe (2 threads) against the unrolled direct
// kernel: F(4x4,3x3) wins 1.1-2.8x on maps of 28x40 and up from 64 input and 64 output channels,
// and with 32 outputs once there are 256 inputs or more; on the 14x20 maps its 20 tiles leave
// the GEMM's lanes idle, and F(2x2,3x3) wins there from 64 outputs; both lose on the 7x10 maps,
// with fewer outputs and for the 2-channel flow predictors, where the transforms dominate.
// fp16 programs get F(2x2,3x3) where F(4x4,3x3) would be chosen: F(4x4)'s transformed values
// lose too much in fp16 (see winograd_weights).
// Remeasured once conv2d shuffled its weights and the transforms stored channel quads (1 thread,
// same core, alternating): F(4x4,3x3) also wins on the pyramid's 16- and 32-channel layers at
// 224x320 and 112x160 (conv1aa/b 0.75-0.80x, conv2aa/b 0.60x the direct time) and on dc_conv6
// (64 to 32, 0.92x); in fp16 F(2x2,3x3) loses there (1.1-1.3x), so those stay direct.
// Remeasured on CPU drivers with the GEMM's positions interleaved in sets (AMD EPYC, 2 threads,
// `--winograd 2 --versus 4` and `--winograd 4 --versus 0`): on the 14x20 maps F(4x4,3x3) now
// wins too, 0.87-0.94x F(2x2)'s time on conv5_0..3 (its GEMM computes 36 positions of 24 lanes'
// tiles against 16 of 72) and 0.72x the direct time on conv5_4 (32 outputs from 629 inputs), so
// CPU drivers take it there from the same channel counts as on the larger maps.
// Remeasured once the transforms stored pairs of floats as 64-bit words and read planar rows as
// RGBA texels (AMD EPYC, 2 threads, `--winograd 6 --versus 0` and `--winograd 4 --versus 0`):
// the context network's last layer (32 inputs, 2 outputs at 112x160), whose direct kernel does 8
// per-lane gathers for every 16 useful multiply-adds, took 0.54x the direct time with F(6x6,3x3)
// and 0.58x with F(4x4,3x3), so CPU drivers take Winograd for such narrow layers on large maps.
int winograd_tile_for(int cin, int cout, int out_pixels, bool fp16, bool cpu) {
  const bool wide = cin >= 64 && (cout >= 64 || (cout >= 32 && cin >= 256));
  if ((out_pixels >= 1024 || (cpu && out_pixels >= 256)) && wide) return fp16 ? 2 : 4;
  if (out_pixels >= 1024 && cin >= 16 && cout >= 16 && !fp16) return 4;
  if (cpu && out_pixels >= 4096 && cin >= 32 && !fp16) return 4;
  if (cin >= 64 && out_pixels >= 256 && cout >= 64) return 2;
  return 0;
}

// F(6x6,3x3) instead of F(4x4,3x3) for layers that read a shared input transform (a dense
// block's), or that transform their own with the positions interleaved in sets (CPU drivers), where
// its GEMM does less work: 64 products per 36 outputs instead of 36 per 16 (19-21 % fewer
// multiply-adds on well-covered maps), counted over the tiles that the GEMM's lanes compute
// (whole tiles per sub-lattice, whole workgroups), idle ones included, and at most 0.92x F(4x4)'s
// to pay for its costlier transforms (8x8 tiles). Its error on the PWC-Net layer fixtures is 4-7e-6
// of the output's largest magnitude (F(4x4): 2-5e-6; the tolerance, as for the direct kernel, is
// 1e-5).
// Measured in the matcher at 448x640 (lavapipe, 2 threads, three alternating --profile runs of
// each tile, the smallest time of each dispatch kind): level 2's dense block, flow predictor and
// dc_conv1 (112x160, one shared transform, 0.80x F(4x4)'s lane work) took 64 and 73 ms less in
// their GEMMs and 37 and 41 ms more in their transforms (two such sets), so about 30 ms less per
// frame pair. Where each layer transforms its own input the transforms decide: with the positions
// in separate planes the pyramid's 224x320 and 112x160 layers and dc_conv6 were 1.05-1.29x slower
// alone (dytanvo-conv-bench); interleaved, which made F(6x6)'s input transform cheaper than
// F(4x4)'s, they took 0.92-0.99x F(4x4)'s time (`--winograd 4 --versus 6`: conv1aa 0.985, conv1b
// 0.961, conv2aa 0.983, conv2b 0.991, dc_conv6 0.923). The 56x80 maps (1.19x the lane work: 140
// tiles of 6 leave a quarter of two workgroups idle) lost (1.1-1.2x), and so did the context
// network's dilation-8 and -16 layers (1.02x and 1.19x the work; dc_conv4 1.10x, dc_conv5 1.27x
// the time), while its dilation-2 and -4 layers (560 tiles of 6 against 1120 of 4: 0.89x the
// work) took 0.966x and 0.968x alone (AMD EPYC Zen 3, 2 threads); in the matcher their GEMMs fell
// from 67.4-69.4 to 60.0-61.0 ms per pair, the transforms as they were (three alternating
// --profile runs each).
bool f6_pays(const rt::Context& ctx, int out_h, int out_w, int dilation) {
  auto lane_products = [&](int tile) { return double(rt::ops::winograd_lane_products(ctx, out_h, out_w, dilation, tile)); };
  return lane_products(6) <= 0.92 * lane_products(4);
}
}  // namespace

ConvLoader::ConvLoader(rt::Program& program)
    : program_(program),
      winograd_enabled_(winograd_wanted(program.context())),
      forced_tile_(forced_winograd_tile()),
      position_group_(rt::ops::winograd_position_group(program.context())) {}

ConvLayer ConvLoader::load(const weights::WeightStore& store, const std::string& key, int out_h, int out_w, int stride,
                           int pad, int dilation) {
  return load_choosing(store, key, out_h, out_w, stride, pad, dilation, false);
}

ConvLayer ConvLoader::load_shared(const weights::WeightStore& store, const std::string& key, int out_h, int out_w,
                                  int dilation) {
  return load_choosing(store, key, out_h, out_w, 1, dilation, dilation, true);
}

ConvLayer ConvLoader::load_choosing(const weights::WeightStore& store, const std::string& key, int out_h, int out_w,
                                    int stride, int pad, int dilation, bool shared_input) {
  const auto& w = weight_of_rank(store, key, 4);
  const rt::ops::Conv2dGeometry g{int(w.shape[2]), int(w.shape[3]), stride, stride, pad, pad, dilation, dilation, 1};
  int tile = winograd_enabled_ && rt::ops::winograd_applies(g)
                 ? winograd_tile_for(int(w.shape[1]), int(w.shape[0]), out_h * out_w, program_.storage() == rt::Element::F16,
                                     program_.context().info().is_cpu())
                 : 0;
  if ((shared_input || position_group_ > 1) && tile == 4 && f6_pays(program_.context(), out_h, out_w, dilation)) tile = 6;
  if (tile && forced_tile_) tile = forced_tile_;
  return load_with_tile(store, w, key, out_h, out_w, g, tile);
}

rt::ops::Conv2dGeometry ConvLoader::geometry_like(const ConvLayer& peer) {
  const int dilation = peer.winograd ? peer.winograd->dilation : 1;
  return rt::ops::Conv2dGeometry::square(3, 1, dilation, dilation);
}

ConvLayer ConvLoader::load_like(const weights::WeightStore& store, const std::string& key, int out_h, int out_w,
                                const ConvLayer& peer) {
  return load_with_tile(store, weight_of_rank(store, key, 4), key, out_h, out_w, geometry_like(peer), tile_like(peer));
}

ConvLayer ConvLoader::load_upsampler_like(const weights::WeightStore& store, const std::string& key, int in_h, int in_w,
                                          const ConvLayer& peer) {
  const auto& w = weight_of_rank(store, key, 4);
  if (w.shape[2] != 4 || w.shape[3] != 4)
    throw weights::WeightError(store.source_name() + ": '" + w.name + "' has shape " + weights::shape_to_string(w.shape) +
                               ", expected a 4x4 transposed-convolution kernel [in, out, 4, 4]");
  const int cin = int(w.shape[0]), cout = int(w.shape[1]);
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
              phases[((out_channel * cin + ci) * 3 + r) * 3 + s] = w.data[((size_t(ci) * cout + o) * 4 + ky) * 4 + kx];
            }
  std::vector<float> bias;
  for (float b : optional_bias(store, key)) bias.insert(bias.end(), 4, b);
  return load_with_tile(key, phases, bias, 4 * cout, cin, in_h, in_w, geometry_like(peer), tile_like(peer));
}

ConvLayer ConvLoader::load_with_tile(const weights::WeightStore& store, const weights::WeightEntry& w,
                                     const std::string& key, int out_h, int out_w, const rt::ops::Conv2dGeometry& g,
                                     int tile) {
  return load_with_tile(key, w.data, optional_bias(store, key), int(w.shape[0]), int(w.shape[1]), out_h, out_w, g, tile);
}

ConvLayer ConvLoader::load_with_tile(const std::string& key, std::span<const float> weight, std::span<const float> bias,
                                     int cout, int cin, int out_h, int out_w, const rt::ops::Conv2dGeometry& g, int tile) {
  ConvLayer layer;
  layer.cout = cout;
  layer.cin = cin;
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

void ConvLoader::record(const std::string& name, const rt::Tensor& x, const ConvLayer& layer, const rt::Tensor& out,
                        rt::ops::Epilogue epilogue, const rt::Tensor* residual, const rt::ops::WinogradLayout& layout) {
  using rt::ops::ChannelLayout;
  if (layer.direct) {
    if (layout.input != ChannelLayout::Planar)
      throw rt::RuntimeError(name + ": the direct convolution takes a planar input here");
    rt::ops::Conv2dLayout direct_layout;
    direct_layout.output = layout.output;
    return rt::ops::conv2d(program_, name, x, *layer.direct, out, epilogue, residual, direct_layout);
  }
  if (!scratch_) scratch_ = rt::ops::make_winograd_scratch(program_, scratch_size_, position_group_);
  if (sharing_ && layout.input == ChannelLayout::Planar) {  // the shared source is planar
    if (record_shared(name, x, *layer.winograd, out, epilogue, residual, layout.output)) return;
    sharing_->input.reset();  // the scratch is about to hold another transform
  }
  rt::ops::conv2d_winograd(program_, name, x, *layer.winograd, out, *scratch_, epilogue, residual, layout);
}

rt::ops::ChannelLayout ConvLoader::handover(const ConvLayer& producer, const ConvLayer& consumer) const {
  const bool single_stores = producer.direct || producer.winograd->dilation > 1;
  const bool quads_pay = single_stores || rt::ops::wide_stores(program_);
  return consumer.winograd && quads_pay && producer.cout % 4 == 0 ? rt::ops::ChannelLayout::ChannelQuads
                                                                    : rt::ops::ChannelLayout::Planar;
}

void ConvLoader::share_input_transform(const rt::Tensor& source, int begin) {
  sharing_ = InputSharing{source, begin, std::nullopt, source.c()};
}

bool ConvLoader::record_shared(const std::string& name, const rt::Tensor& x, const rt::ops::WinogradWeights& w,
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

double ConvLoader::macs(const rt::Shape& input, const ConvLayer& layer) const {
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
