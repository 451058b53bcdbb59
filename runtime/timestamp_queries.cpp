#include "runtime/timestamp_queries.h"

#include <algorithm>
#include <string>

#include "runtime/context.h"
#include "runtime/error.h"

namespace dytanvo::rt {

TimestampQueries::TimestampQueries(const Context& ctx, uint32_t count)
    : device_(ctx.device()), period_ns_(ctx.info().timestamp_period_ns) {
  VkQueryPoolCreateInfo qi{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
  qi.queryType = VK_QUERY_TYPE_TIMESTAMP;
  qi.queryCount = count;
  vk_check(vkCreateQueryPool(device_, &qi, nullptr, &pool_), "vkCreateQueryPool");
}

TimestampQueries::~TimestampQueries() {
  if (pool_) vkDestroyQueryPool(device_, pool_, nullptr);
}

void TimestampQueries::reset(VkCommandBuffer cb, uint32_t first, uint32_t count) const {
  vkCmdResetQueryPool(cb, pool_, first, count);
}

void TimestampQueries::write(VkCommandBuffer cb, VkPipelineStageFlagBits stage, uint32_t query) const {
  vkCmdWriteTimestamp(cb, stage, pool_, query);
}

void TimestampQueries::read(uint32_t first, uint32_t last, std::vector<uint64_t>& stamps) const {
  if (last <= first) return;
  vk_check(vkGetQueryPoolResults(device_, pool_, first, last - first, (last - first) * 8, stamps.data() + first, 8,
                                 VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
           "vkGetQueryPoolResults");
}

DescriptorPool::DescriptorPool(const Context& ctx, uint32_t sets, uint32_t descriptors_per_type)
    : device_(ctx.device()) {
  VkDescriptorPoolSize sizes[2] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, std::max(descriptors_per_type, 1u)},
                                   {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, std::max(descriptors_per_type, 1u)}};
  VkDescriptorPoolCreateInfo pi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  pi.maxSets = std::max(sets, 1u);
  pi.poolSizeCount = 2;
  pi.pPoolSizes = sizes;
  vk_check(vkCreateDescriptorPool(device_, &pi, nullptr, &pool_), "vkCreateDescriptorPool");
}

DescriptorPool::~DescriptorPool() {
  if (pool_) vkDestroyDescriptorPool(device_, pool_, nullptr);
}

VkDescriptorSet DescriptorPool::allocate(VkDescriptorSetLayout layout, const char* what) const {
  VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  ai.descriptorPool = pool_;
  ai.descriptorSetCount = 1;
  ai.pSetLayouts = &layout;
  VkDescriptorSet set = VK_NULL_HANDLE;
  vk_check(vkAllocateDescriptorSets(device_, &ai, &set), std::string("vkAllocateDescriptorSets (") + what + ")");
  return set;
}

}  // namespace dytanvo::rt
