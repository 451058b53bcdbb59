// The building blocks rigidmask's networks share (spec/segnet.md §0, §2.1, §4.1), loaded by
// reference key with BatchNorm folded and recorded through a network builder: CBR / CB / VC
// convolutions, the stride-2 residual block, pyramid pooling, upconvs and the bfmodule U-Net
// (bfmodule and bfmodule_feat). VcnNet (forward_VCN) and SegHead (the segmentation head) use them.
#pragma once

#include <array>
#include <string>

#include "dytanvo/nn/network_builder.h"
#include "runtime/weights/weight_store.h"

namespace dytanvo {

inline constexpr float kRigidmaskSlope = 0.1f;  // every LeakyReLU of SegNet

class RigidmaskBlocks {
 public:
  RigidmaskBlocks(NetworkBuilder& nn, const weights::WeightStore& store) : nn_(nn), store_(store) {}

  struct ResBlock {
    ConvLayer conv1, conv2, downsample;
  };
  struct PyramidPooling {
    std::array<ConvLayer, 3> paths;
    std::array<std::array<int, 2>, 3> kernels;  // (kh, kw) of path 0, 1, 2
  };
  // bfmodule(Cin, Cout) or, with `feat`, bfmodule_feat (its last CBR `iconv2` and conv `proj2`);
  // sizes halve by ceil(n / 2) from h x w, four times.
  struct BfModule {
    ConvLayer proj;
    ResBlock res3, res5, res6, res7;
    PyramidPooling pyramid;
    ConvLayer up6, iconv5, up5, iconv4, up4, iconv3, up3, iconv2, pred;
    std::array<int, 5> h{}, w{};  // the input size, then each stride-2 stage's
  };

  // Loading, by reference key.
  ConvLayer cbr(const std::string& key, int out_h, int out_w, int stride = 1, const char* unit = "cbr_unit");
  ConvLayer vc(const std::string& key, int out_h, int out_w, int dilation = 1);  // conv + bias + BN
  ResBlock res_block(const std::string& key, int out_h, int out_w);
  PyramidPooling pyramid_pooling(const std::string& key, int h, int w);
  BfModule bf_module(const std::string& key, int h, int w, bool feat = false);

  // Recording.
  void conv(const std::string& name, const rt::Tensor& x, const ConvLayer& layer, const rt::Tensor& out, bool leaky,
            const rt::Tensor* residual = nullptr);
  void res_block(const ResBlock& b, const rt::Tensor& x, const rt::Tensor& out, const std::string& name);
  void pyramid(const PyramidPooling& pp, const rt::Tensor& x, const rt::Tensor& out, const std::string& name);
  void upconv(const ConvLayer& layer, const rt::Tensor& coarse, const rt::Tensor& out, const std::string& name);
  void bf_module(const BfModule& m, const rt::Tensor& x, const rt::Tensor& out, const std::string& name);

 private:
  NetworkBuilder& nn_;
  const weights::WeightStore& store_;
};

// BL (align_corners False, segnet.md §0.1) of x to out's size: out = multiply * BL(x) (+ add).
void rigidmask_bilinear(rt::Program& p, const std::string& name, const rt::Tensor& x, const rt::Tensor& out,
                        float multiply = 1.0f, const rt::Tensor* add = nullptr);

}  // namespace dytanvo
