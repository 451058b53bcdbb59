// A layer's weights read from a weight store by its reference key, on the host: a rank check,
// the optional bias, convolutions (HostConv) and BatchNorm statistics, and BatchNorm (eval) folded
// into the convolution before it, once at load time (one convolution with a bias where the
// reference runs two ops; changes rounding only).
#pragma once

#include <span>
#include <string>
#include <vector>

#include "runtime/weights/weight_store.h"

namespace dytanvo {

// A convolution's weights on the host, as the planner takes them: [cout, cin / groups, kh, kw]
// row-major and one bias per output channel (empty: none). The weight's shape does not say how
// many groups a layer has: the network does.
struct HostConv {
  std::string key;
  int cout = 0, cin_per_group = 0, kh = 0, kw = 0;
  std::vector<float> weight, bias;
  int groups = 1;
  int cin() const { return cin_per_group * groups; }
};

// BatchNorm2d's running statistics and affine parameters, per output channel.
struct BatchNormParams {
  std::span<const float> weight, bias, running_mean, running_var;
  float eps = 1e-5f;
};

// `<key>.weight`, which must have `rank` dimensions.
const weights::WeightEntry& weight_of_rank(const weights::WeightStore& store, const std::string& key, size_t rank);
// `<key>.bias`, or nothing where the layer has none.
std::span<const float> optional_bias(const weights::WeightStore& store, const std::string& key);
// `<key>.weight` (rank 4) and `<key>.bias` if present, of a convolution in `groups` groups.
HostConv read_conv(const weights::WeightStore& store, const std::string& key, int groups = 1);
// `<key>.weight` (rank 5: a Conv3d whose kernel is flat along one axis, [out, in, k, k, 1] or
// [out, in, 1, k, k], as a k x k HostConv over the other two) and `<key>.bias` if present.
HostConv read_conv3d(const weights::WeightStore& store, const std::string& key);
// `<key>.weight`, `.bias`, `.running_mean`, `.running_var`, each of `channels` values.
BatchNormParams read_batchnorm(const weights::WeightStore& store, const std::string& key, int channels,
                               float eps = 1e-5f);
// conv then BN(eval) as one convolution: w' = w s, b' = (b - mean) s + beta with
// s = gamma / sqrt(var + eps), computed in double and rounded once.
HostConv fold_batchnorm(const HostConv& conv, const BatchNormParams& bn);

}  // namespace dytanvo
