#include "runtime/host_transfer.h"

#include <array>
#include <cstring>

#include <Eigen/Core>

namespace dytanvo::rt {

// One copy region per dense run of the view (per batch item of an NCHW channel slice), so strided
// views of any rank transfer correctly.
std::vector<VkBufferCopy> view_regions(const Tensor& t, bool to_device) {
  const Dims& d = t.dims();
  // The innermost axes that are one dense block form each run.
  int outer = d.rank();
  uint64_t run = 1;
  while (outer > 0 && (d[outer - 1] == 1 || t.stride(outer - 1) == run)) run *= uint64_t(d[--outer]);
  std::vector<VkBufferCopy> regions;
  const uint64_t eb = element_bytes(t.element());
  std::array<int64_t, kMaxRank> index{};
  for (uint64_t host = 0; host < uint64_t(d.numel()); host += run) {
    uint64_t device = t.element_offset();
    for (int i = 0; i < outer; ++i) device += uint64_t(index[i]) * t.stride(i);
    regions.push_back(to_device ? VkBufferCopy{host * eb, device * eb, run * eb}
                                : VkBufferCopy{device * eb, host * eb, run * eb});
    for (int i = outer - 1; i >= 0 && ++index[i] == d[i]; --i) index[i] = 0;
  }
  return regions;
}

// Host floats to a staging area holding `element`s, and back.
void encode(std::span<const float> from, Element element, void* to) {
  if (element == Element::F32) {
    std::memcpy(to, from.data(), from.size() * 4);
    return;
  }
  auto* half = static_cast<Eigen::half*>(to);
  for (size_t i = 0; i < from.size(); ++i) half[i] = Eigen::half(from[i]);  // round to nearest even
}
void decode(const void* from, Element element, std::span<float> to) {
  if (element == Element::F32) {
    std::memcpy(to.data(), from, to.size() * 4);
    return;
  }
  const auto* half = static_cast<const Eigen::half*>(from);
  for (size_t i = 0; i < to.size(); ++i) to[i] = float(half[i]);
}

}  // namespace dytanvo::rt
