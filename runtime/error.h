// Errors raised by the runtime. Every Vulkan result is checked and turned into a VulkanError
// that says which call failed and in what context.
#pragma once

#include <vulkan/vulkan.h>

#include <stdexcept>
#include <string>

namespace dytanvo::rt {

class RuntimeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class VulkanError : public RuntimeError {
 public:
  VulkanError(VkResult result, const std::string& what);
  VkResult result() const { return result_; }

 private:
  VkResult result_;
};

const char* vk_result_name(VkResult r);

inline void vk_check(VkResult r, const char* what) {
  if (r != VK_SUCCESS) throw VulkanError(r, what);
}
inline void vk_check(VkResult r, const std::string& what) {
  if (r != VK_SUCCESS) throw VulkanError(r, what);
}

}  // namespace dytanvo::rt
