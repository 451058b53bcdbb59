// Shape checks shared by the ops (each failure names the op, the tensor and what was expected),
// and the optional per-output-channel bias constant the convolution ops share.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "runtime/program.h"

#include "runtime/error.h"
#include "runtime/tensor.h"

namespace dytanvo::rt::ops {

using rt::expect_dims;
using rt::expect_rank;
using rt::expect_shape;

inline void expect_channels(const std::string& op, const char* role, const Tensor& t, int c) {
  if (t.c() != c)
    throw RuntimeError(op + ": " + role + " '" + t.name() + "' " + t.shape().str() + " has " + std::to_string(t.c()) +
                       " channels, expected " + std::to_string(c));
}

// A cost volume: a dense rank-6 tensor {N, U, V, C, H, W} (runtime/ops/displacement_conv.h).
inline void expect_cost_volume(const std::string& op, const char* role, const Tensor& t) {
  expect_rank(op, role, t, 6);
  if (!t.contiguous()) throw RuntimeError(op + ": " + role + " '" + t.name() + "' must be a dense cost volume");
}

inline void expect_size(const std::string& what, size_t got, size_t want) {
  if (got != want)
    throw RuntimeError(what + ": " + std::to_string(got) + " values, expected " + std::to_string(want));
}

// Workgroups of `per_group` items each for `items` items, as one grid dimension (at most 65535,
// the count every Vulkan device takes); `what` says what is too large otherwise.
inline uint32_t grid_groups(uint64_t items, uint32_t per_group, const std::string& what) {
  const uint64_t groups = (items + per_group - 1) / per_group;
  if (groups > 65535) throw RuntimeError(what);
  return uint32_t(groups);
}

// `<name>.bias` as a [1, n, 1, 1] constant, or nothing when the layer has no bias.
inline std::optional<Tensor> bias_constant(Program& program, const std::string& name, std::span<const float> bias) {
  if (bias.empty()) return std::nullopt;
  return program.constant({1, int(bias.size()), 1, 1}, name + ".bias", std::vector<float>(bias.begin(), bias.end()));
}

}  // namespace dytanvo::rt::ops
