#include "dytanvo/layers.h"

#include "runtime/error.h"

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
