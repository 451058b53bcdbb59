#include "dytanvo/nn/layer_weights.h"

#include <cmath>

namespace dytanvo {
namespace {

const weights::WeightEntry& entry_of_shape(const weights::WeightStore& store, const std::string& name,
                                           const std::vector<int64_t>& shape) {
  const auto& e = store.at(name);
  if (e.shape != shape)
    throw weights::WeightError(store.source_name() + ": '" + e.name + "' has shape " + weights::shape_to_string(e.shape) +
                               ", expected " + weights::shape_to_string(shape));
  return e;
}

}  // namespace

const weights::WeightEntry& weight_of_rank(const weights::WeightStore& store, const std::string& key, size_t rank) {
  const auto& w = store.at(key + ".weight");
  if (w.shape.size() != rank)
    throw weights::WeightError(store.source_name() + ": '" + w.name + "' has shape " + weights::shape_to_string(w.shape) +
                               ", expected rank " + std::to_string(rank));
  return w;
}

std::span<const float> optional_bias(const weights::WeightStore& store, const std::string& key) {
  const auto* b = store.find(key + ".bias");
  return b ? b->data : std::span<const float>{};
}

HostConv read_conv(const weights::WeightStore& store, const std::string& key, int groups) {
  const auto& w = weight_of_rank(store, key, 4);
  HostConv c{key, int(w.shape[0]), int(w.shape[1]), int(w.shape[2]), int(w.shape[3]),
             std::vector<float>(w.data.begin(), w.data.end()), {}, groups};
  if (groups < 1 || c.cout % groups != 0)
    throw weights::WeightError(store.source_name() + ": '" + w.name + "' has " + std::to_string(c.cout) +
                               " output channels, which " + std::to_string(groups) + " groups do not divide");
  // The bias's length is the manifest's to check: a transposed convolution's weight is read here
  // too ([in, out, kh, kw], its bias [out]).
  const auto bias = optional_bias(store, key);
  c.bias.assign(bias.begin(), bias.end());
  return c;
}

HostConv read_conv3d(const weights::WeightStore& store, const std::string& key) {
  const auto& w = weight_of_rank(store, key, 5);
  const bool flat_last = w.shape[4] == 1, flat_first = w.shape[2] == 1;
  if (!flat_last && !flat_first)
    throw weights::WeightError(store.source_name() + ": '" + w.name + "' is a 3-D kernel flat along no axis");
  // Dropping the flat axis leaves the row-major order as it is.
  const int kh = int(flat_last ? w.shape[2] : w.shape[3]), kw = int(flat_last ? w.shape[3] : w.shape[4]);
  HostConv c{key, int(w.shape[0]), int(w.shape[1]), kh, kw, std::vector<float>(w.data.begin(), w.data.end()), {}, 1};
  const auto bias = optional_bias(store, key);
  c.bias.assign(bias.begin(), bias.end());
  return c;
}

BatchNormParams read_batchnorm(const weights::WeightStore& store, const std::string& key, int channels, float eps) {
  auto get = [&](const char* what) { return entry_of_shape(store, key + "." + what, {channels}).data; };
  return {get("weight"), get("bias"), get("running_mean"), get("running_var"), eps};
}

HostConv fold_batchnorm(const HostConv& conv, const BatchNormParams& bn) {
  const size_t n = size_t(conv.cout);
  if (bn.weight.size() != n || bn.bias.size() != n || bn.running_mean.size() != n || bn.running_var.size() != n)
    throw weights::WeightError("BatchNorm after '" + conv.key + "': " + std::to_string(bn.weight.size()) +
                               " channels, expected " + std::to_string(n));
  HostConv folded = conv;
  folded.bias.assign(n, 0.0f);
  const size_t per_channel = size_t(conv.cin_per_group) * conv.kh * conv.kw;
  for (size_t o = 0; o < n; ++o) {
    const double scale = double(bn.weight[o]) / std::sqrt(double(bn.running_var[o]) + double(bn.eps));
    for (size_t i = 0; i < per_channel; ++i)
      folded.weight[o * per_channel + i] = float(double(conv.weight[o * per_channel + i]) * scale);
    const double bias = conv.bias.empty() ? 0.0 : double(conv.bias[o]);
    folded.bias[o] = float((bias - double(bn.running_mean[o])) * scale + double(bn.bias[o]));
  }
  return folded;
}

}  // namespace dytanvo
