#include "runtime/kernel.h"

#include "runtime/error.h"
#include "runtime/shader_registry.h"

namespace dytanvo::rt {

std::string KernelDesc::key() const {
  std::string k = variant() + "/b" + std::to_string(bindings) + "/t" + std::to_string(texel_bindings) + "/p" +
                  std::to_string(push_bytes) + "/l";
  for (uint32_t v : local_size) k += std::to_string(v) + ",";
  k += "/c";
  for (uint32_t v : constants) k += std::to_string(v) + ",";
  return k;
}

Kernel::Kernel(VkDevice device, VkPipelineCache cache, const KernelDesc& desc) : device_(device), desc_(desc) {
  const std::string variant = desc.variant();
  auto words = shaders::find(variant);
  if (words.empty()) throw RuntimeError("no embedded shader named '" + variant + "' (shaders/" + desc.shader + ".comp)");
  const std::string what = " (shader " + variant + ")";

  VkShaderModuleCreateInfo mi{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  mi.codeSize = words.size() * sizeof(uint32_t);
  mi.pCode = words.data();
  vk_check(vkCreateShaderModule(device_, &mi, nullptr, &module_), "vkCreateShaderModule" + what);

  std::vector<VkDescriptorSetLayoutBinding> bindings(desc.bindings);
  for (uint32_t i = 0; i < desc.bindings; ++i)
    bindings[i] = {i,
                   (desc.texel_bindings >> i) & 1u ? VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER
                                                   : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                   1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
  VkDescriptorSetLayoutCreateInfo si{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  si.bindingCount = desc.bindings;
  si.pBindings = bindings.data();
  vk_check(vkCreateDescriptorSetLayout(device_, &si, nullptr, &set_layout_), "vkCreateDescriptorSetLayout" + what);

  VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, desc.push_bytes};
  VkPipelineLayoutCreateInfo li{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  li.setLayoutCount = 1;
  li.pSetLayouts = &set_layout_;
  li.pushConstantRangeCount = desc.push_bytes ? 1 : 0;
  li.pPushConstantRanges = desc.push_bytes ? &range : nullptr;
  vk_check(vkCreatePipelineLayout(device_, &li, nullptr, &layout_), "vkCreatePipelineLayout" + what);

  std::vector<uint32_t> values{desc.local_size[0], desc.local_size[1], desc.local_size[2]};
  values.insert(values.end(), desc.constants.begin(), desc.constants.end());
  std::vector<VkSpecializationMapEntry> entries(values.size());
  for (uint32_t i = 0; i < values.size(); ++i) entries[i] = {i, i * 4u, 4};
  VkSpecializationInfo spec{static_cast<uint32_t>(entries.size()), entries.data(), values.size() * 4, values.data()};

  VkComputePipelineCreateInfo pi{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  pi.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
  pi.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  pi.stage.module = module_;
  pi.stage.pName = "main";
  pi.stage.pSpecializationInfo = &spec;
  pi.layout = layout_;
  vk_check(vkCreateComputePipelines(device_, cache, 1, &pi, nullptr, &pipeline_),
           "vkCreateComputePipelines" + what);
}

Kernel::~Kernel() {
  if (pipeline_) vkDestroyPipeline(device_, pipeline_, nullptr);
  if (layout_) vkDestroyPipelineLayout(device_, layout_, nullptr);
  if (set_layout_) vkDestroyDescriptorSetLayout(device_, set_layout_, nullptr);
  if (module_) vkDestroyShaderModule(device_, module_, nullptr);
}

}  // namespace dytanvo::rt
