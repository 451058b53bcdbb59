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

// With `block` > 0 no tensor straddles a multiple of `block` bytes, so the arena can be split into
// buffers of `block` bytes (a device's binding range) with every tensor inside one; every request
// must then fit in a block, and `block` must be a multiple of `alignment`. Plans that fit in one
// block are the same with or without it.
ArenaPlan plan_arena(const std::vector<ArenaRequest>& requests, uint64_t alignment, uint64_t block = 0);

// v rounded up to a multiple of a.
constexpr uint64_t align_up(uint64_t v, uint64_t a) { return (v + a - 1) / a * a; }

}  // namespace dytanvo::rt
