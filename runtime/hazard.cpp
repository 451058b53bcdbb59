#include "runtime/hazard.h"

#include <algorithm>

namespace dytanvo::rt {
namespace {
bool any_overlap(std::span<const ByteRange> a, const std::vector<ByteRange>& b) {
  return std::any_of(a.begin(), a.end(), [&](const ByteRange& x) {
    return std::any_of(b.begin(), b.end(), [&](const ByteRange& y) { return x.overlaps(y); });
  });
}
}  // namespace

bool HazardTracker::needs_barrier(std::span<const ByteRange> reads, std::span<const ByteRange> writes) const {
  return any_overlap(reads, pending_writes_) || any_overlap(writes, pending_writes_) || any_overlap(writes, pending_reads_);
}

void HazardTracker::barrier() {
  pending_reads_.clear();
  pending_writes_.clear();
}

void HazardTracker::access(std::span<const ByteRange> reads, std::span<const ByteRange> writes) {
  pending_reads_.insert(pending_reads_.end(), reads.begin(), reads.end());
  pending_writes_.insert(pending_writes_.end(), writes.begin(), writes.end());
}

bool HazardTracker::next(std::span<const ByteRange> reads, std::span<const ByteRange> writes) {
  const bool barrier_needed = needs_barrier(reads, writes);
  if (barrier_needed) barrier();
  access(reads, writes);
  return barrier_needed;
}

}  // namespace dytanvo::rt
