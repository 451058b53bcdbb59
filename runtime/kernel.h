// A compute pipeline: embedded SPIR-V + descriptor layout (N storage buffers) + push constants
// + specialization constants. Specialization constant ids 0..2 are the workgroup size
// (`layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;`); ids from 3
// on are the shader's own.
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace dytanvo::rt {

struct KernelDesc {
  std::string shader;                   // shaders/<shader>.comp
  uint32_t bindings = 1;                // buffers at bindings 0..bindings-1
  // Bit i set: binding i is a uniform texel buffer (samplerBuffer, R32_SFLOAT) instead of a
  // storage buffer. CPU drivers fetch texels per lane far more cheaply than they load storage
  // buffers at per-lane addresses, so hot per-lane reads go through texel buffers.
  uint32_t texel_bindings = 0;
  uint32_t push_bytes = 0;              // size of the push-constant block
  std::array<uint32_t, 3> local_size{64, 1, 1};
  std::vector<uint32_t> constants;      // specialization constants 3, 4, ...
  bool fp16 = false;                    // the variant compiled for fp16 storage (<shader>_fp16)
  std::string variant() const { return fp16 ? shader + "_fp16" : shader; }  // embedded SPIR-V name
  std::string key() const;
};

class Kernel {
 public:
  // Compiles `desc` on `device`, through `cache` (the context's pipeline cache, or none).
  Kernel(VkDevice device, VkPipelineCache cache, const KernelDesc& desc);
  ~Kernel();
  Kernel(const Kernel&) = delete;
  Kernel& operator=(const Kernel&) = delete;

  const KernelDesc& desc() const { return desc_; }
  VkPipeline pipeline() const { return pipeline_; }
  VkPipelineLayout layout() const { return layout_; }
  VkDescriptorSetLayout set_layout() const { return set_layout_; }

 private:
  VkDevice device_;
  KernelDesc desc_;
  VkShaderModule module_ = VK_NULL_HANDLE;
  VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
};

}  // namespace dytanvo::rt
