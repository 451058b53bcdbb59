#include "random_weights.h"

#include <cmath>
#include <random>
#include <set>
#include <string>

#include "runtime/weights/safetensors.h"

namespace dytanvo::bench {

std::filesystem::path write_random_weights(const std::vector<weights::ExpectedTensor>& manifest,
                                           const std::filesystem::path& path, uint32_t seed,
                                           const std::vector<FixedTensor>& extra) {
  std::set<std::string> batchnorms;  // key prefixes of the BatchNorm layers
  for (const auto& t : manifest)
    if (t.name.ends_with(".running_var")) batchnorms.insert(t.name.substr(0, t.name.size() - 12));
  auto batchnorm_of = [&](const std::string& name, const std::string& suffix) {
    return name.ends_with(suffix) && batchnorms.count(name.substr(0, name.size() - suffix.size()));
  };
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  std::vector<std::vector<float>> data;
  std::vector<weights::TensorToWrite> tensors;
  for (const auto& t : manifest) {
    int64_t n = 1, fan_in = 1;
    for (size_t i = 0; i < t.shape.size(); ++i) n *= t.shape[i], fan_in *= i ? t.shape[i] : 1;
    const float scale = t.shape.size() > 1 ? 1.0f / std::sqrt(float(fan_in)) : 0.01f;
    auto& v = data.emplace_back(size_t(n));
    for (float& x : v) x = normal(rng) * scale;
    if (batchnorm_of(t.name, ".running_var"))
      for (float& x : v) x = 1.0f + std::fabs(x);
    if (batchnorm_of(t.name, ".weight"))
      for (float& x : v) x = t.name.find(".bn3.") != std::string::npos ? 0.2f : 1.0f + x;
  }
  for (size_t i = 0; i < manifest.size(); ++i)
    tensors.push_back({manifest[i].name, weights::DType::F32, manifest[i].shape,
                       std::as_bytes(std::span<const float>(data[i]))});
  for (const auto& t : extra)
    tensors.push_back({t.name, weights::DType::F32, t.shape, std::as_bytes(std::span<const float>(t.values))});
  weights::write_safetensors(path, tensors, {{"content", "random weights for dytanvo-bench"}});
  return path;
}

}  // namespace dytanvo::bench
