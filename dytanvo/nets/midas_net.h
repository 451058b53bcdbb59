// MiDaS v2.1 large ("MidasNet", spec/midas.md): a ResNeXt-101 32x8d encoder, four RefineNet-style
// fusion blocks and a non-negative head, recorded into a Program. It depends on frame t only, so
// the odometry records it once per frame pair.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "dytanvo/nn/network_builder.h"
#include "runtime/program.h"
#include "runtime/weights/weight_store.h"

namespace dytanvo {

class MidasNet {
 public:
  // Checks `store` against the MiDaS manifest and loads the weights (BatchNorm folded); h x w is
  // the network input, multiples of 32. The head's x2 upsample (128 channels at the full size,
  // 132 MB at 448x576, more than lavapipe's 128 MiB buffer range) runs in channel chunks of at
  // most `head_chunk_bytes` (0: a quarter of the device's buffer range), each read by its share
  // of output_conv.2, so that only one chunk is ever stored.
  MidasNet(rt::Program& program, const weights::WeightStore& store, int h, int w, bool keep_intermediates = false,
           uint64_t head_chunk_bytes = 0);

  // The [1,3,h,w] input (normalised as SegNet prepares it, spec/segnet.md §6.5).
  const rt::Tensor& input() const { return input_; }
  // input -> out [1,1,h,w], inverse depth before SegNet's clamp. With keep_intermediates each
  // stage (stem + layer1 + layer1_rn, layer2 + layer2_rn, ..., refinenet4 .. refinenet1, head)
  // is a segment of its own, named in stage_segments(), so that a test can run them one by one
  // and feed each the reference's inputs.
  void record(const rt::Tensor& out, const std::string& tag = "midas");
  const std::vector<int>& stage_segments() const { return stage_segments_; }

  // Intermediates by the names of tests/reference/midas_ref.py (only with keep_intermediates).
  const NamedTensors& intermediates() const { return nn_.kept(); }
  double macs() const { return nn_.macs(); }

  static void check_size(int h, int w);

 private:
  struct Bottleneck {
    ConvLayer conv1, conv2, conv3;
    std::optional<ConvLayer> downsample;
    int stride = 1;
  };
  struct ResidualUnit {
    ConvLayer conv1, conv2;
  };
  struct Fusion {
    std::optional<ResidualUnit> unit1;  // absent in refinenet4 (one input)
    ResidualUnit unit2;
  };
  rt::Tensor encoder_stage(int stage, rt::Tensor x, const std::string& tag);
  void bottleneck(const Bottleneck& b, const rt::Tensor& x, int width, const rt::Tensor& out, const std::string& name);
  void residual_unit(const ResidualUnit& u, const rt::Tensor& x, const rt::Tensor& out, const std::string& name);
  rt::Tensor fusion(int r, const rt::Tensor* coarser, const rt::Tensor& skip, const std::string& tag);
  void begin_stage(const std::string& name);
  void load_head_conv2(const weights::WeightStore& store, int h, int w, uint64_t chunk_bytes);
  void record_head(const rt::Tensor& path_1, const rt::Tensor& out, const std::string& tag);
  void conv(const std::string& name, const rt::Tensor& x, const ConvLayer& layer, const rt::Tensor& out, bool relu,
            const rt::Tensor* residual = nullptr);

  rt::Program& program_;
  int h_, w_;
  NetworkBuilder nn_;
  rt::Tensor input_;
  ConvLayer stem_;
  std::array<std::vector<Bottleneck>, 4> stages_;
  std::array<ConvLayer, 4> rn_;
  std::array<Fusion, 4> fusions_;  // refinenet1..4
  std::array<ConvLayer, 2> head_;       // output_conv.0, .4
  std::vector<ConvLayer> head_conv2_;  // output_conv.2 by input-channel chunk (the bias in the first)
  int head_chunk_channels_ = 0;
  std::vector<int> stage_segments_;
  // A stage's activations in channel quads (see MidasNet::bottleneck) where its output's reader,
  // the stage's *_rn projection, takes them: a Winograd layer (a direct 3x3 reads planar inputs).
  std::array<bool, 4> stage_quads_{};
};

}  // namespace dytanvo
