// A VkBuffer with its own memory. Device buffers are device-local where the device has such
// memory; staging buffers are host-visible and stay mapped.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <string>

namespace dytanvo::rt {

class Context;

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
  // A view of the whole buffer for uniform texel buffer bindings (made once per format):
  // R32_SFLOAT when `components` is 1, R32G32B32A32_SFLOAT (one texel per 4 floats) when 4.
  VkBufferView texel_view(int components = 1);

 private:
  VkDevice device_;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  uint64_t bytes_;
  void* mapped_ = nullptr;
  VkBufferView texel_view_ = VK_NULL_HANDLE, texel4_view_ = VK_NULL_HANDLE;
  std::string name_;
};

}  // namespace dytanvo::rt
