// PWC-DC matching network (spec/matching-pwc.md), recorded into a Program. The pyramid of each
// frame is computed once into storage the caller owns, so frame t+1's features serve as frame
// t's in the next pair.
#pragma once

#include <array>
#include <string>

#include "dytanvo/nn/network_builder.h"
#include "runtime/program.h"
#include "runtime/weights/weight_store.h"

namespace dytanvo {

class PwcNet {
 public:
  static constexpr int kChannels[7] = {3, 16, 32, 64, 96, 128, 196};  // per level (0 = image)

  struct Pyramid {
    std::array<rt::Tensor, 7> level;  // level[1..6]; level[0] unused
  };

  // Checks `store` against the PWC manifest (one error listing every problem) and loads the
  // weights. H and W: network input size, multiples of 64.
  PwcNet(rt::Program& program, const weights::WeightStore& store, int height, int width,
         bool keep_intermediates = false);

  // Persistent storage for one frame's pyramid.
  Pyramid make_pyramid(const std::string& tag);
  // image [1,3,H,W] (BGR / 255) -> out.level[1..6].
  void pyramid(const rt::Tensor& image, const Pyramid& out, const std::string& tag);
  // Flow of frame t -> t+1 at level 2, [1,2,H/4,W/4], in input pixels / 20.
  void decode(const Pyramid& f1, const Pyramid& f2, const rt::Tensor& flow);

  // Intermediates by the names the PyTorch reference uses (only with keep_intermediates).
  const NamedTensors& intermediates() const { return nn_.kept(); }
  // The spec's count for a pair (matching-pwc.md §10: both images' pyramids and the decoder), so
  // GFLOP/s compare with the reference's work; this runtime computes one pyramid per pair and
  // reuses the previous frame's.
  double macs_per_pair() const { return 2 * pyramid_macs_ + decoder_macs_; }

  static void check_size(int height, int width);

 private:
  struct Level {  // decoder weights of level l
    std::array<ConvLayer, 5> dense;
    ConvLayer predict;
    rt::ops::ConvTranspose2dWeights deconv;  // unused at level 2
    ConvLayer upfeat;  // as a phase convolution (ConvPlanner::load_upsampler_like); unused at level 2
  };
  void conv(const std::string& name, const rt::Tensor& x, const ConvLayer& w, const rt::Tensor& out,
            bool leaky, const rt::Tensor* residual = nullptr, const rt::ops::WinogradLayout& layout = {});
  void dense_block(int level, const rt::Tensor& d);
  rt::Tensor level_input(int level, const Pyramid& f1, const Pyramid& f2, const rt::Tensor& d_prev);

  rt::Program& program_;
  int height_, width_;
  NetworkBuilder nn_;
  ConvPlanner& convs_;
  std::array<std::array<ConvLayer, 3>, 7> pyramid_weights_;
  std::array<Level, 7> levels_;
  std::array<ConvLayer, 7> context_;
  double pyramid_macs_ = 0, decoder_macs_ = 0;
};

}  // namespace dytanvo
