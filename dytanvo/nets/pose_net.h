// VOFlowRes pose network and its 5-channel input (spec/pose-voflowres.md), recorded into a
// Program. The input tensor is persistent: the intrinsics layer is written into it once per run,
// and each pass rewrites only the masked flow and the 1 - mask channel.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "dytanvo/nn/network_builder.h"
#include "runtime/program.h"
#include "runtime/weights/weight_store.h"

namespace dytanvo {

class PoseNet {
 public:
  // Checks `store` against the VOFlowRes manifest and loads the weights; h x w is the flow grid.
  PoseNet(rt::Program& program, const weights::WeightStore& store, int h, int w, bool keep_intermediates = false);

  // The [1,5,h,w] input: channels 3-4 take the intrinsics layer (Program::write before running).
  const rt::Tensor& input() const { return input_; }
  rt::Tensor intrinsics_slot() const { return input_.channels(3, 2); }

  // One pose pass: flow [1,2,h,w] (px/20), mask [1,1,h,w] (1 = dynamic) -> raw [1,6,1,1]
  // (before pose_norm). `tag` names the dispatches (e.g. "pose1").
  void record(const rt::Tensor& flow, const rt::Tensor& mask, const rt::Tensor& raw, const std::string& tag);

  const NamedTensors& intermediates() const { return nn_.kept(); }
  double macs_per_pass() const { return macs_per_pass_; }

  // Multiplies the raw output by pose_norm, in float32 like the reference.
  static std::vector<float> scale_motion(const std::vector<float>& raw);
  static void check_grid(int h, int w);

 private:
  struct Block {
    ConvLayer conv1, conv2;
    std::optional<ConvLayer> downsample;
  };
  void conv(const std::string& name, const rt::Tensor& x, const ConvLayer& w, const rt::Tensor& out, bool relu,
            const rt::Tensor* residual = nullptr, const rt::ops::WinogradLayout& layout = {});

  rt::Program& program_;
  int h_, w_;
  NetworkBuilder nn_;
  ConvPlanner& convs_;
  rt::Tensor input_;
  std::array<ConvLayer, 3> first_;
  std::vector<std::vector<Block>> layers_;
  std::array<rt::ops::LinearWeights, 3> trans_, rot_;
  double macs_per_pass_ = 0;  // counted in the first pass
};

}  // namespace dytanvo
