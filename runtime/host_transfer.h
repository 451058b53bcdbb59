// Host transfers of tensor views: the copy regions of a strided view, and floats to and from a
// staging area of fp32 or fp16 elements.
#pragma once

#include <vulkan/vulkan.h>

#include <span>
#include <vector>

#include "runtime/tensor.h"

namespace dytanvo::rt {

// One copy region per dense run of `t` (host side packed), to or from the device.
std::vector<VkBufferCopy> view_regions(const Tensor& t, bool to_device);
void encode(std::span<const float> from, Element element, void* to);
void decode(const void* from, Element element, std::span<float> to);

}  // namespace dytanvo::rt
