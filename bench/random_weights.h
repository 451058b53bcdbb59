// Random weights for a network's manifest, for timing without the released checkpoints.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "runtime/weights/weight_store.h"

namespace dytanvo::bench {

// Normal values scaled by 1/sqrt(fan-in) (vectors by 0.01), so activations stay finite and normal
// (denormals or NaNs would distort CPU timings); BatchNorm variances and scales near 1, and the
// last BatchNorm of a residual bottleneck (`.bn3`) small, so that deep residual stacks do too.
// `extra`: further tensors written as given (e.g. a SegNet checkpoint's input means).
struct FixedTensor {
  std::string name;
  std::vector<int64_t> shape;
  std::vector<float> values;
};
std::filesystem::path write_random_weights(const std::vector<weights::ExpectedTensor>& manifest,
                                           const std::filesystem::path& path, uint32_t seed,
                                           const std::vector<FixedTensor>& extra = {});

}  // namespace dytanvo::bench
