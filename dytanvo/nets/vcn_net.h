// SegNet's first half, forward_VCN (spec/segnet.md §2-§5): the pspnet features of both frames,
// volumetric matching over five levels with 4-D cost volumes (runtime/ops/correlation4d.h,
// displacement_conv.h), the out-of-range head, the optical expansion and the depth-change net.
// It runs once per frame pair; its four outputs stay on the device for the segmentation head.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "dytanvo/manifests/manifests.h"
#include "dytanvo/nets/rigidmask_blocks.h"
#include "dytanvo/nn/network_builder.h"
#include "runtime/ops/correlation4d.h"
#include "runtime/ops/displacement_conv.h"
#include "runtime/context.h"
#include "runtime/program.h"
#include "runtime/weights/weight_store.h"

namespace dytanvo {

class VcnNet {
 public:
  static constexpr int kLevels = 5;  // pyramid levels 6 .. 2

  // Checks `store` against the SegNet manifest of `variant` and loads the weights (BatchNorm
  // folded); h x w is the segmentation input (segnet_input_size), multiples of 64, at least 128.
  VcnNet(rt::Program& program, const weights::WeightStore& store, manifests::SegnetVariant variant, int h, int w,
         bool keep_intermediates = false);

  // [2, 3, h, w]: frames t and t + 1 as SegNet takes them (RGB, mean-subtracted, §1.4).
  const rt::Tensor& input() const { return input_; }

  struct Outputs {
    rt::Tensor flow;     // [1, 2, h/4, w/4] level-2 flow, quarter-resolution pixels (flow2)
    rt::Tensor oor;      // [1, 1, h/4, w/4] out-of-range logit (oor2)
    rt::Tensor dchange;  // [1, 1, h, w] log depth change (dchange2)
    rt::Tensor dc_unc;   // [1, 1, h, w] its uncertainty (zeros for the KITTI variant)
  };
  Outputs make_outputs(const std::string& tag = "vcn");
  // input -> outputs. With keep_intermediates each stage (pspnet; per level its matching, up to
  // the hypotheses, and its fusion; the expansion) is a segment of its own, named in
  // stage_segments(), so a test can feed each the reference's inputs.
  void record(const Outputs& out);
  const std::vector<int>& stage_segments() const { return stage_segments_; }

  // Intermediates by the names of tests/reference/make_vcn_fixtures.py (with keep_intermediates).
  const NamedTensors& intermediates() const { return nn_.kept(); }
  double macs() const { return nn_.macs(); }

  static void check_size(int h, int w);
  // Throws unless the finest cost volume fits one binding of the device.
  static void check_volume_fits(const rt::Context& ctx, int h, int w);

 private:
  using ResBlock = RigidmaskBlocks::ResBlock;
  using PyramidPooling = RigidmaskBlocks::PyramidPooling;
  using BfModule = RigidmaskBlocks::BfModule;
  struct Pspnet {
    ConvLayer conv1_1, conv1_2, conv1_3;
    ResBlock res3, res5, res6, res7;
    PyramidPooling pyramid;
    ConvLayer up6, iconv5, up5, iconv4, up4, iconv3, up3, iconv2;
  };
  // sepConv4d: the displacement-plane conv (`conv2`, run first) and the spatial one (`conv1`).
  struct SepConv {
    rt::ops::DisplacementConvWeights uv;
    ConvLayer hw;
    int stride = 1, hw_stride = 1;
  };
  struct SepBlock {
    SepConv conv1, conv2;
    std::optional<rt::ops::DisplacementConvWeights> project;  // strided, not full: projfeat4d
    std::optional<SepConv> downsample;                        // strided, full: a 1x1 sepConv4d
  };
  struct Level {
    rt::ops::Correlation4dWeights project;
    SepBlock conva1, conva2, convb3, convb2, convb1;
    SepConv p;
    std::vector<ConvLayer> fusion;
    int channels = 0, cb = 0, hypotheses = 0, h = 0, w = 0;
    bool full = false;
  };

  // Loading, by reference key.
  Pspnet load_pspnet();
  SepConv sep_conv(const std::string& key, int stride, bool full, bool batchnorm, int kernel = 3);
  SepBlock sep_block(const std::string& key, int stride, bool full);
  Level load_level(int level);

  // Recording.
  void begin_stage(const std::string& name);
  void pspnet(const rt::Tensor& image, const std::array<rt::Tensor, kLevels>& features, int item);
  rt::Tensor sep(const SepConv& s, const rt::Tensor& x, bool relu_out, const rt::Tensor* residual,
                 const std::string& name);
  rt::Tensor sep_block(const SepBlock& b, const rt::Tensor& x, const std::string& name);
  rt::Tensor butterfly(const Level& lv, const rt::Tensor& cost, const std::string& name);
  void level(int l, const rt::Tensor& features, const rt::Tensor* coarser_flow, const Outputs& out);
  void expansion(const Outputs& out);

  rt::Program& program_;
  const weights::WeightStore& store_;
  int h_, w_;
  bool exp_unc_;
  NetworkBuilder nn_;
  RigidmaskBlocks blocks_;
  rt::Tensor input_;
  Pspnet psp_;
  std::array<Level, kLevels> levels_;
  std::vector<ConvLayer> oor_;
  ConvLayer f3d2v2_, f3d2v3_, dcnetv1_, dcnetv2_, dcnetv3_, dcnetv4_;
  BfModule f3d2_, dcnet_;
  std::array<rt::Tensor, kLevels> features_;   // pspnet outputs conv6 .. conv2 of both frames
  std::array<rt::Tensor, kLevels> flows_;      // each level's fused flow
  std::array<rt::Tensor, kLevels> fusion_in_;  // [entropies | hypotheses | c1] per level
  std::vector<int> stage_segments_;
};

}  // namespace dytanvo
