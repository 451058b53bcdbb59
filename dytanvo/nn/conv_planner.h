// The convolution planner: reads a layer's weights by its reference key (BatchNorm folded in
// where the layer has one), chooses its path (Winograd tile or the direct kernel) by the device's
// tuning, packs it into the program's constants, and records it. Shapes come from the file; the
// network's manifest check has already vouched for them.
#pragma once

#include <span>
#include <string>

#include "dytanvo/nn/layer_weights.h"
#include "runtime/ops/conv2d.h"
#include "runtime/ops/conv_transpose2d.h"
#include "runtime/ops/linear.h"
#include "runtime/ops/winograd.h"
#include "runtime/weights/weight_store.h"

namespace dytanvo {

// `<key>.weight` [in, out, kh, kw] and `<key>.bias`.
rt::ops::ConvTranspose2dWeights load_deconv(rt::Program& program, const weights::WeightStore& store,
                                            const std::string& key, int stride = 2, int pad = 1);
// `<key>.weight` [out, in] and `<key>.bias`.
rt::ops::LinearWeights load_linear(rt::Program& program, const weights::WeightStore& store, const std::string& key);

// A convolution loaded for the fastest path: a Winograd tile for 3x3 stride-1 layers with enough
// channels and pixels where the device profits from it (rt::Tuning's rules per layer shape;
// F(6x6,3x3) for readers of a shared transform on large maps), the direct kernel otherwise.
struct ConvLayer {
  std::optional<rt::ops::Conv2dWeights> direct;
  std::optional<rt::ops::WinogradWeights> winograd;
  int cin = 0, cout = 0;  // all groups'
};

// Decides the path per layer and sizes the Winograd scratch that all of them share.
class ConvPlanner {
 public:
  explicit ConvPlanner(rt::Program& program);
  // `out_h` x `out_w`: the layer's output size (the Winograd tiling depends on it).
  ConvLayer load(const weights::WeightStore& store, const std::string& key, int out_h, int out_w, int stride = 1,
                 int pad = 1, int dilation = 1);
  // `conv_key` followed by the BatchNorm `bn_key` (eval, eps 1e-5), folded into one convolution
  // of `groups` groups.
  ConvLayer load_with_batchnorm(const weights::WeightStore& store, const std::string& conv_key, const std::string& bn_key,
                                int out_h, int out_w, int stride = 1, int pad = 1, int dilation = 1, int groups = 1);
  // A convolution from weights already on the host (e.g. folded, or made by the network).
  ConvLayer load(const HostConv& conv, int out_h, int out_w, int stride = 1, int pad = 1, int dilation = 1);
  // The direct kernel whatever the tuning: for inputs the Winograd path cannot take (batches).
  ConvLayer load_direct(const HostConv& conv, int stride = 1, int pad = 1, int dilation = 1);
  // A 3x3 stride-1 layer (pad = dilation) that will read a shared input transform with others
  // (see share_input_transform), as load(); on large undilated maps with F(6x6,3x3) where load()
  // takes F(4x4,3x3): fewer products for each reader, the costlier transform paid once. Every
  // layer sharing one transform must be loaded alike (load_shared, or load_like a peer).
  ConvLayer load_shared(const weights::WeightStore& store, const std::string& key, int out_h, int out_w,
                        int dilation = 1);
  // A 3x3 stride-1 layer reading the same shared input transform as `peer` (see
  // share_input_transform): with peer's Winograd tile and dilation, whatever its own channel
  // counts (its transform is already paid for, so only its GEMM and output transform run: 4x
  // fewer multiply-adds than the direct kernel with F(4x4,3x3), even for 2 outputs), or direct
  // when peer is direct.
  ConvLayer load_like(const weights::WeightStore& store, const std::string& key, int out_h, int out_w,
                      const ConvLayer& peer);
  // A transposed convolution with kernel 4, stride 2 and padding 1 (PWC-Net's upsamplers,
  // `<key>.weight` [in, out, 4, 4]) as a 3x3 convolution of its `in_h` x `in_w` input with 4
  // outputs per output channel o: channel 4 o + 2 py + px holds output pixel (2y + py, 2x + px)
  // at input pixel (y, x), so rt::ops::pixel_shuffle(2) of the result is the transposed
  // convolution. Loaded like `peer` (see load_like): an upsampler that reads a dense block's
  // tensor then runs only a GEMM and an output transform.
  ConvLayer load_upsampler_like(const weights::WeightStore& store, const std::string& key, int in_h, int in_w,
                                const ConvLayer& peer);
  // The transposed convolution's own multiply-adds (in x out x 4x4 per input pixel), for GFLOP/s
  // comparable with the spec's counts.
  static double upsampler_macs(const rt::Shape& input, const ConvLayer& phases) {
    return double(input.n) * input.h * input.w * phases.cin * (phases.cout / 4) * 16;
  }
  // Records one convolution; call after the last load(). `layout`: of the input and output (a
  // direct layer reads channel quads only where unpadded; it may write them whatever its taps).
  void record(const std::string& name, const rt::Tensor& x, const ConvLayer& layer, const rt::Tensor& out,
              rt::ops::Epilogue epilogue, const rt::Tensor* residual = nullptr,
              const rt::ops::WinogradLayout& layout = {});
  // The layout in which `producer` hands its output to `consumer` (its only reader): channel
  // quads when the consumer is a Winograd layer (its input transform then fetches 4 channels per
  // texel) and the producer would otherwise store each value on its own (the direct kernel, or a
  // dilated Winograd layer, whose tile rows are not adjacent pixels), or where the program takes
  // the wide stores (rt::ops::wide_stores: a pixel's 4 channels as two 64-bit words, against
  // three words per tile row and channel of F(6x6)'s planar rows); else planar (without the wide
  // stores, quads from undilated Winograd layers were slower: docs/kernels.md, "Handovers").
  rt::ops::ChannelLayout handover(const ConvLayer& producer, const ConvLayer& consumer) const;
  // Until end_input_sharing(), Winograd convolutions whose input is a channel suffix [s, c) of
  // `source`, s >= `begin`, share one input transform: each channel is transformed once (a dense
  // block, where each layer writes in front of the channels it reads, transforms only the new
  // ones). The caller must not write source channels that a convolution has read meanwhile.
  // Another Winograd convolution in between overwrites the shared transform; later ones then
  // transform again.
  void share_input_transform(const rt::Tensor& source, int begin);
  void end_input_sharing() { sharing_.reset(); }
  double macs(const rt::Shape& input, const ConvLayer& layer) const;

 private:
  ConvLayer load_choosing(const HostConv& conv, int out_h, int out_w, int stride, int pad, int dilation,
                          bool shared_input);
  // Tile 0 for the direct kernel.
  ConvLayer load_with_tile(const HostConv& conv, int out_h, int out_w, const rt::ops::Conv2dGeometry& g, int tile);
  // A 3x3 stride-1 layer reading peer's input: peer's Winograd tile (0: direct) and dilation.
  static int tile_like(const ConvLayer& peer) { return peer.winograd ? peer.winograd->tile : 0; }
  static rt::ops::Conv2dGeometry geometry_like(const ConvLayer& peer);

  rt::Program& program_;
  bool winograd_enabled_;
  int forced_tile_;  // rt::Tuning::forced_winograd_tile, 0 if none
  // The scratch's Winograd position sets: with sets of more than 1, F(6x6,3x3) also for layers
  // that transform their own input (see f6_pays in conv_planner.cpp).
  int position_group_;
  rt::ops::WinogradScratchSize scratch_size_;
  std::optional<rt::ops::WinogradScratch> scratch_;

  struct InputSharing {
    rt::Tensor source;
    int begin = 0;
    std::optional<rt::ops::WinogradInput> input;  // made by the first Winograd convolution
    int transformed_from = 0;                     // source channels [transformed_from, c) are in it
  };
  // A convolution of `x` from the shared transform, transforming the channels it lacks; false
  // when the transform cannot serve it.
  bool record_shared(const std::string& name, const rt::Tensor& x, const rt::ops::WinogradWeights& w,
                     const rt::Tensor& out, rt::ops::Epilogue epilogue, const rt::Tensor* residual,
                     rt::ops::ChannelLayout output);
  std::optional<InputSharing> sharing_;
};

}  // namespace dytanvo
