#include "runtime/buffer.h"

#include <cstdio>

#include "runtime/context.h"
#include "runtime/error.h"
#include "runtime/host_memory.h"

namespace dytanvo::rt {
namespace {

std::string mib(uint64_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f MiB", bytes / 1048576.0);
  return text;
}

}  // namespace

Buffer::Buffer(const Context& ctx, uint64_t bytes, Kind kind, std::string name)
    : ctx_(ctx), device_(ctx.device()), bytes_(bytes), name_(std::move(name)) {
  if (bytes == 0) bytes = 4;  // Vulkan forbids empty buffers; an empty tensor still needs a binding
  const std::string what = " for buffer '" + name_ + "' (" + std::to_string(bytes) + " bytes)";
  if (kind == Kind::Device && bytes > ctx.info().max_storage_buffer_range)
    throw RuntimeError("buffer '" + name_ + "' needs " + std::to_string(bytes) + " bytes, more than the device's maxStorageBufferRange " +
                       std::to_string(ctx.info().max_storage_buffer_range));
  const bool import = kind == Kind::Device && ctx.info().host_pointer_import && bytes >= kHostImportMinBytes;
  VkExternalMemoryBufferCreateInfo external{VK_STRUCTURE_TYPE_EXTERNAL_MEMORY_BUFFER_CREATE_INFO};
  external.handleTypes = VK_EXTERNAL_MEMORY_HANDLE_TYPE_HOST_ALLOCATION_BIT_EXT;
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.pNext = import ? &external : nullptr;
  bi.size = bytes;
  bi.usage = kind == Kind::Device ? kDeviceBufferUsage : VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  bi.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  vk_check(vkCreateBuffer(device_, &bi, nullptr, &buffer_), "vkCreateBuffer" + what);

  VkMemoryRequirements req{};
  vkGetBufferMemoryRequirements(device_, buffer_, &req);
  const VkMemoryPropertyFlags host = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  try {
    if (!(import && import_host_memory(ctx, req))) {
      VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
      ai.allocationSize = req.size;
      ai.memoryTypeIndex = kind == Kind::Device
                               ? ctx.memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, 0)
                               : ctx.memory_type(req.memoryTypeBits, host | VK_MEMORY_PROPERTY_HOST_CACHED_BIT, host);
      const VkResult r = vkAllocateMemory(device_, &ai, nullptr, &memory_);
      if (r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY)
        throw VulkanError(r, "allocating " + mib(req.size) + " for buffer '" + name_ + "' with " +
                                 mib(ctx.allocated_bytes()) + " already allocated, " +
                                 mib(ctx.allocated_bytes() + req.size) + " in all (the device's memory heap is " +
                                 mib(ctx.heap_bytes(ai.memoryTypeIndex)) +
                                 "; a smaller network size or frame, or fewer networks, need less)");
      vk_check(r, "vkAllocateMemory" + what);
      memory_bytes_ = req.size;
    }
  } catch (...) {
    vkDestroyBuffer(device_, buffer_, nullptr);
    throw;
  }
  ctx.count_allocation(int64_t(memory_bytes_));
  vk_check(vkBindBufferMemory(device_, buffer_, memory_, 0), "vkBindBufferMemory" + what);
  if (kind == Kind::Staging) vk_check(vkMapMemory(device_, memory_, 0, VK_WHOLE_SIZE, 0, &mapped_), "vkMapMemory" + what);
}

// Maps huge-page host memory for the buffer and imports it as its memory; false (nothing kept)
// where that fails or the device turns the import down, so that the driver's own memory serves.
bool Buffer::import_host_memory(const Context& ctx, const VkMemoryRequirements& req) {
  std::unique_ptr<HugePageMapping> mapping;
  uint32_t types = 0;
  try {
    mapping = std::make_unique<HugePageMapping>(req.size);
    types = req.memoryTypeBits & ctx.host_pointer_memory_types(mapping->data());
  } catch (const RuntimeError&) {
    return false;  // no mapping (out of address space) or no answer from the driver
  }
  if (types == 0) return false;
  VkImportMemoryHostPointerInfoEXT imported{VK_STRUCTURE_TYPE_IMPORT_MEMORY_HOST_POINTER_INFO_EXT};
  imported.handleType = VK_EXTERNAL_MEMORY_HANDLE_TYPE_HOST_ALLOCATION_BIT_EXT;
  imported.pHostPointer = mapping->data();
  VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  ai.pNext = &imported;
  ai.allocationSize = mapping->bytes();
  ai.memoryTypeIndex = ctx.memory_type(types, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, 0);
  if (vkAllocateMemory(device_, &ai, nullptr, &memory_) != VK_SUCCESS) {
    memory_ = VK_NULL_HANDLE;
    return false;
  }
  host_ = std::move(mapping);
  memory_bytes_ = ai.allocationSize;
  return true;
}

VkBufferView Buffer::texel_view(int components, Element element) {
  if (components != 1 && components != 4)
    throw RuntimeError("texel view of buffer '" + name_ + "': components must be 1 or 4, not " + std::to_string(components));
  const bool half = element == Element::F16, quad = components == 4;
  VkBufferView& view = views_[half][quad];
  if (!view) {
    static constexpr VkFormat kFormats[2][2] = {{VK_FORMAT_R32_SFLOAT, VK_FORMAT_R32G32B32A32_SFLOAT},
                                                {VK_FORMAT_R16_SFLOAT, VK_FORMAT_R16G16B16A16_SFLOAT}};
    const uint64_t texel_bytes = uint64_t(element_bytes(element)) * components;
    VkBufferViewCreateInfo vi{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
    vi.buffer = buffer_;
    vi.format = kFormats[half][quad];
    vi.offset = 0;
    vi.range = (bytes_ / texel_bytes) * texel_bytes;  // whole texels only
    vk_check(vkCreateBufferView(device_, &vi, nullptr, &view), "vkCreateBufferView for buffer '" + name_ + "'");
  }
  return view;
}

Buffer::~Buffer() {
  for (auto& per_element : views_)
    for (VkBufferView view : per_element)
      if (view) vkDestroyBufferView(device_, view, nullptr);
  if (mapped_) vkUnmapMemory(device_, memory_);
  if (buffer_) vkDestroyBuffer(device_, buffer_, nullptr);
  if (memory_) vkFreeMemory(device_, memory_, nullptr);
  ctx_.count_allocation(-int64_t(memory_bytes_));
}

}  // namespace dytanvo::rt
