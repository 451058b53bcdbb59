#include "dytanvo/nets/seg_head.h"

#include "runtime/ops/eltwise.h"

namespace dytanvo {
namespace {

using rt::Tensor;

constexpr int kMaps = 10;         // fgnetv1..10
constexpr int kMapWidth = 16;     // each one's output channels
constexpr int kHypotheses = 6;    // the weighted maps: #1-#5 and #8
constexpr int kPredictions = 7;   // fgnet's: 6 weights and a residual
constexpr float kWeightScale = 1.0f / 20.0f, kResidualScale = 1.0f / 200.0f;

// Map k's first input channel and channel count (X0n and X1n have three).
int map_channel(int k) { return k < 8 ? k : 8 + 3 * (k - 8); }
int map_channels(int k) { return k < 8 ? 1 : 3; }
// Hypothesis c's input channel: maps #1-#5, then #8.
int hypothesis_channel(int c) { return c < 5 ? c : 7; }

}  // namespace

SegHead::SegHead(rt::Program& program, const weights::WeightStore& store, int h, int w, int out_h, int out_w,
                 bool keep_intermediates)
    : program_(program), h_(h), w_(w), out_h_(out_h), out_w_(out_w), nn_(program, keep_intermediates),
      blocks_(nn_, store) {
  input_ = program.persistent({1, kCostChannels, h, w}, "head_costs_in");
  for (int k = 0; k < kMaps; ++k) fgnetv_.push_back(blocks_.vc("fgnetv" + std::to_string(k + 1), h, w));
  fgnet_ = blocks_.bf_module("fgnet", h, w, true);
}

void SegHead::record(const Tensor& logits) {
  nn_.keep("costs_in", input_);
  Tensor costs = nn_.make({1, kMaps * kMapWidth, h_, w_}, "costs");
  for (int k = 0; k < kMaps; ++k)
    blocks_.conv("fgnetv" + std::to_string(k + 1), input_.channels(map_channel(k), map_channels(k)), fgnetv_[k],
                 costs.channels(k * kMapWidth, kMapWidth), true);
  Tensor y = nn_.make({1, kPredictions, h_, w_}, "pred2");
  blocks_.bf_module(fgnet_, costs, y, "fgnet");

  // sum_c (y_c / 20) * hps_c, summed in channel order, then + y_6 / 200 (as the reference sums).
  Tensor weights = program_.intermediate({1, kHypotheses, h_, w_}, "head.weights");
  rt::ops::scale_shift(program_, "head.weights", y.channels(0, kHypotheses), kWeightScale, 0.0f, weights);
  Tensor terms = program_.intermediate({1, kHypotheses, h_, w_}, "head.terms");
  rt::ops::mul(program_, "head.terms0", weights.channels(0, 5), input_.channels(0, 5), terms.channels(0, 5));
  rt::ops::mul(program_, "head.terms5", weights.channels(5, 1), input_.channels(hypothesis_channel(5), 1),
               terms.channels(5, 1));
  Tensor sum = terms.channels(0, 1);
  for (int c = 1; c < kHypotheses; ++c) {
    Tensor next = program_.intermediate({1, 1, h_, w_}, "head.sum" + std::to_string(c));
    rt::ops::add(program_, "head.sum" + std::to_string(c), sum, terms.channels(c, 1), next);
    sum = next;
  }
  Tensor residual = program_.intermediate({1, 1, h_, w_}, "head.residual");
  rt::ops::scale_shift(program_, "head.residual", y.channels(kHypotheses, 1), kResidualScale, 0.0f, residual);
  Tensor low = nn_.make({1, 1, h_, w_}, "fgmask_low");
  rt::ops::add(program_, "head.fgmask", sum, residual, low);
  rigidmask_bilinear(program_, "head.fgmask_up", low, logits);
}

}  // namespace dytanvo
