// SegNet's segmentation head (spec/segnet.md §6.7), the last stage of forward(): the ten scaled
// cost maps on the NN_s grid (128 x w, w = floor(128 W / H)), each through its own VC (fgnetv1..10)
// into 160 channels, the bfmodule_feat U-Net `fgnet` giving 7 maps y, and the logits
//   fgmask = sum_c (y_c / 20) * hps_c + y_6 / 200,  hps = the cost maps #1-#5 and #8,
// bilinearly resized to the segmentation input (foreground = positive).
#pragma once

#include <string>

#include "dytanvo/nets/rigidmask_blocks.h"
#include "runtime/program.h"
#include "runtime/weights/weight_store.h"

namespace dytanvo {

class SegHead {
 public:
  // Channels of the input: the maps #1-#8 of §6.7's table one each, X0n and X1n three each.
  static constexpr int kCostChannels = 14;

  // `store`: a SegNet checkpoint (its fgnet* tensors); h x w the head's grid, out_h x out_w the
  // segmentation input size.
  SegHead(rt::Program& program, const weights::WeightStore& store, int h, int w, int out_h, int out_w,
          bool keep_intermediates = false);

  // [1, 14, h, w]: the scaled cost maps in the table's order (the multipliers applied).
  const rt::Tensor& input() const { return input_; }
  // input -> logits [1, 1, out_h, out_w].
  void record(const rt::Tensor& logits);

  // "costs" [1,160,h,w], "pred2" [1,7,h,w], "fgmask_low" [1,1,h,w] (with keep_intermediates).
  const NamedTensors& intermediates() const { return nn_.kept(); }
  double macs() const { return nn_.macs(); }

 private:
  rt::Program& program_;
  int h_, w_, out_h_, out_w_;
  NetworkBuilder nn_;
  RigidmaskBlocks blocks_;
  rt::Tensor input_;
  std::vector<ConvLayer> fgnetv_;  // fgnetv1..10
  RigidmaskBlocks::BfModule fgnet_;
};

}  // namespace dytanvo
