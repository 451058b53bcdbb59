#include "runtime/host_memory.h"

#include <sys/mman.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "runtime/error.h"

namespace dytanvo::rt {

HugePageMapping::HugePageMapping(uint64_t bytes) {
  bytes_ = (bytes + kHugePage - 1) / kHugePage * kHugePage;
  // Map one huge page more than needed, then trim both ends to a huge-page boundary: mmap alone
  // only promises 4 KiB alignment, and the kernel backs only aligned 2 MiB ranges with huge pages.
  const uint64_t reserved = bytes_ + kHugePage;
  void* raw = mmap(nullptr, reserved, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (raw == MAP_FAILED)
    throw RuntimeError("cannot map " + std::to_string(bytes_) + " bytes of host memory for a device buffer: " +
                       std::strerror(errno));
  const auto begin = reinterpret_cast<uintptr_t>(raw);
  const uintptr_t aligned = (begin + kHugePage - 1) / kHugePage * kHugePage;
  if (aligned > begin) munmap(raw, aligned - begin);
  const uintptr_t end = begin + reserved, used_end = aligned + bytes_;
  if (end > used_end) munmap(reinterpret_cast<void*>(used_end), end - used_end);
  data_ = reinterpret_cast<void*>(aligned);
  advised_ = madvise(data_, bytes_, MADV_HUGEPAGE) == 0;
}

HugePageMapping::~HugePageMapping() {
  if (data_) munmap(data_, bytes_);
}

}  // namespace dytanvo::rt
