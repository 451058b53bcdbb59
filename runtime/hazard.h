// Decides where a barrier is needed between dispatches: before a dispatch that reads what an
// earlier one wrote (RAW), writes what an earlier one wrote (WAW) or writes what an earlier one
// still reads (WAR), counting only accesses since the last barrier. Pure; unit-tested.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace dytanvo::rt {

struct ByteRange {
  const void* buffer = nullptr;  // identity of the buffer
  uint64_t begin = 0, end = 0;   // [begin, end) in bytes
  bool overlaps(const ByteRange& o) const { return buffer == o.buffer && begin < o.end && o.begin < end; }
};

class HazardTracker {
 public:
  bool needs_barrier(std::span<const ByteRange> reads, std::span<const ByteRange> writes) const;
  void barrier();
  void access(std::span<const ByteRange> reads, std::span<const ByteRange> writes);
  // Convenience: barrier if needed, then record the access. Returns whether a barrier was placed.
  bool next(std::span<const ByteRange> reads, std::span<const ByteRange> writes);

 private:
  std::vector<ByteRange> pending_reads_, pending_writes_;
};

}  // namespace dytanvo::rt
