// Memory plan for a program's intermediates: tensors whose lifetimes (in dispatch steps) do not
// overlap may share bytes. Greedy by size (largest first, lowest fitting offset), as in
// TensorFlow Lite's arena planner; pure, so it is unit-tested without a device.
#pragma once

#include <cstdint>
#include <vector>

namespace dytanvo::rt {

struct ArenaRequest {
  uint64_t bytes = 0;
  uint32_t first = 0;  // first step that touches the tensor
  uint32_t last = 0;   // last step that touches it (inclusive)
};

struct ArenaPlan {
  std::vector<uint64_t> offsets;  // one per request, in request order
  uint64_t total = 0;             // bytes the arena needs
};

ArenaPlan plan_arena(const std::vector<ArenaRequest>& requests, uint64_t alignment);

// v rounded up to a multiple of a.
constexpr uint64_t align_up(uint64_t v, uint64_t a) { return (v + a - 1) / a * a; }

}  // namespace dytanvo::rt
