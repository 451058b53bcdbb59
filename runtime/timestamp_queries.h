// A pool of timestamp queries (one RAII object per VkQueryPool): the program writes one stamp at
// the start of each segment and one after each dispatch, and reads the device times back.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <vector>

namespace dytanvo::rt {

class Context;

class TimestampQueries {
 public:
  TimestampQueries(const Context& ctx, uint32_t count);
  ~TimestampQueries();
  TimestampQueries(const TimestampQueries&) = delete;
  TimestampQueries& operator=(const TimestampQueries&) = delete;

  void reset(VkCommandBuffer cb, uint32_t first, uint32_t count) const;
  void write(VkCommandBuffer cb, VkPipelineStageFlagBits stage, uint32_t query) const;
  // Stamps [first, last) into stamps[first, last), waiting for them; `stamps` holds all.
  void read(uint32_t first, uint32_t last, std::vector<uint64_t>& stamps) const;
  double period_ns() const { return period_ns_; }

 private:
  VkDevice device_;
  VkQueryPool pool_ = VK_NULL_HANDLE;
  double period_ns_;
};

// A descriptor pool sized for a program's dispatches; each allocation names the dispatch.
class DescriptorPool {
 public:
  DescriptorPool(const Context& ctx, uint32_t sets, uint32_t descriptors_per_type);
  ~DescriptorPool();
  DescriptorPool(const DescriptorPool&) = delete;
  DescriptorPool& operator=(const DescriptorPool&) = delete;

  VkDescriptorSet allocate(VkDescriptorSetLayout layout, const char* what) const;

 private:
  VkDevice device_;
  VkDescriptorPool pool_ = VK_NULL_HANDLE;
};

}  // namespace dytanvo::rt
