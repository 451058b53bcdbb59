// Host memory for the device buffers of CPU drivers (lavapipe), imported into Vulkan with
// VK_EXT_external_memory_host. A CPU driver's device memory is plain host memory in 4 KiB pages;
// a Winograd transform writes or reads 36 or 64 positions, each its own stream pages apart, so
// every batch of lanes touches dozens of pages and the data TLB misses. Mapped here, the memory
// is advised for transparent huge pages (2 MiB): the matcher's transforms took 0.83-0.88x the
// time and its GEMMs 0.96x (lavapipe, three alternating runs each with and without huge pages).
#pragma once

#include <cstdint>

namespace dytanvo::rt {

// An anonymous private mapping, aligned to and rounded up to whole huge pages, with
// madvise(MADV_HUGEPAGE) asked for. The kernel may still back it with small pages (THP off,
// or none free): the memory works either way.
class HugePageMapping {
 public:
  static constexpr uint64_t kHugePage = uint64_t(2) << 20;
  explicit HugePageMapping(uint64_t bytes);  // throws RuntimeError when the mapping fails
  ~HugePageMapping();
  HugePageMapping(const HugePageMapping&) = delete;
  HugePageMapping& operator=(const HugePageMapping&) = delete;

  void* data() const { return data_; }
  uint64_t bytes() const { return bytes_; }  // a multiple of kHugePage
  bool advised() const { return advised_; }  // madvise(MADV_HUGEPAGE) succeeded

 private:
  void* data_ = nullptr;
  uint64_t bytes_ = 0;
  bool advised_ = false;
};

}  // namespace dytanvo::rt
