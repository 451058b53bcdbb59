// Reading a layer's weights from a weight file by its reference key, straight into a program's
// constants. Shapes come from the file; the network's manifest check has already vouched for them.
#pragma once

#include <string>

#include "runtime/ops/conv2d.h"
#include "runtime/ops/conv_transpose2d.h"
#include "runtime/ops/linear.h"
#include "runtime/weights/weight_store.h"

namespace dytanvo {

// `<key>.weight` [out, in/groups, kh, kw] and `<key>.bias` (if present).
rt::ops::Conv2dWeights load_conv(rt::Program& program, const weights::WeightStore& store, const std::string& key,
                                 int stride = 1, int pad = 1, int dilation = 1);
// `<key>.weight` [in, out, kh, kw] and `<key>.bias`.
rt::ops::ConvTranspose2dWeights load_deconv(rt::Program& program, const weights::WeightStore& store,
                                            const std::string& key, int stride = 2, int pad = 1);
// `<key>.weight` [out, in] and `<key>.bias`.
rt::ops::LinearWeights load_linear(rt::Program& program, const weights::WeightStore& store, const std::string& key);

// Tensors a network exposes by name (its intermediates when kept, for parity tests).
using NamedTensors = std::vector<std::pair<std::string, rt::Tensor>>;

}  // namespace dytanvo
