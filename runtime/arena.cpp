#include "runtime/arena.h"

#include <algorithm>
#include <numeric>

namespace dytanvo::rt {
namespace {

bool lifetimes_overlap(const ArenaRequest& a, const ArenaRequest& b) { return a.first <= b.last && b.first <= a.last; }

struct Placed {
  uint64_t begin, end;
  size_t request;
};

}  // namespace

ArenaPlan plan_arena(const std::vector<ArenaRequest>& requests, uint64_t alignment, uint64_t block) {
  std::vector<size_t> order(requests.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return requests[a].bytes > requests[b].bytes; });

  ArenaPlan plan;
  plan.offsets.assign(requests.size(), 0);
  std::vector<Placed> placed;  // kept sorted by begin
  for (size_t r : order) {
    const uint64_t size = align_up(std::max<uint64_t>(requests[r].bytes, 1), alignment);
    // The candidate, moved to the next block where it would straddle a block boundary.
    auto inside_a_block = [&](uint64_t c) {
      return block == 0 || c / block == (c + size - 1) / block ? c : (c / block + 1) * block;
    };
    // Walk the live neighbours in address order and take the first gap that fits.
    uint64_t candidate = 0;
    for (const Placed& p : placed) {
      if (!lifetimes_overlap(requests[r], requests[p.request])) continue;
      if (p.begin >= candidate + size) break;
      candidate = inside_a_block(std::max(candidate, align_up(p.end, alignment)));
    }
    plan.offsets[r] = candidate;
    plan.total = std::max(plan.total, candidate + size);
    Placed entry{candidate, candidate + size, r};
    placed.insert(std::upper_bound(placed.begin(), placed.end(), entry,
                                   [](const Placed& a, const Placed& b) { return a.begin < b.begin; }),
                  entry);
  }
  return plan;
}

}  // namespace dytanvo::rt
