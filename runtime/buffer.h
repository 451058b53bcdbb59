// A VkBuffer with its own memory. Device buffers are device-local where the device has such
// memory; staging buffers are host-visible and stay mapped.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <memory>
#include <string>

#include "runtime/tensor.h"

namespace dytanvo::rt {

class Context;
class HugePageMapping;

// Device buffers from this size on are imported host memory where the device allows it
// (DeviceInfo::host_pointer_import): rounded up to whole 2 MiB pages, smaller ones would waste
// too much.
constexpr uint64_t kHostImportMinBytes = uint64_t(2) << 20;

class Buffer {
 public:
  enum class Kind { Device, Staging };
  Buffer(const Context& ctx, uint64_t bytes, Kind kind, std::string name);
  ~Buffer();
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;

  VkBuffer handle() const { return buffer_; }
  uint64_t bytes() const { return bytes_; }
  const std::string& name() const { return name_; }
  void* mapped() const { return mapped_; }  // staging buffers only
  // The imported host memory behind a device buffer, or null (see kHostImportMinBytes).
  const HugePageMapping* host_memory() const { return host_.get(); }
  // A view of the whole buffer for uniform texel buffer bindings (made once per format): one
  // texel per element (R32_SFLOAT / R16_SFLOAT) when `components` is 1, one per 4 elements
  // (R32G32B32A32_SFLOAT / R16G16B16A16_SFLOAT) when 4.
  VkBufferView texel_view(int components, Element element);

 private:
  bool import_host_memory(const Context& ctx, const VkMemoryRequirements& req);

  const Context& ctx_;
  VkDevice device_;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  uint64_t memory_bytes_ = 0;  // what memory_ takes, counted in ctx_.allocated_bytes()
  uint64_t bytes_;
  void* mapped_ = nullptr;
  std::unique_ptr<HugePageMapping> host_;
  VkBufferView views_[2][2] = {};  // [fp16][4 components]
  std::string name_;
};

}  // namespace dytanvo::rt
