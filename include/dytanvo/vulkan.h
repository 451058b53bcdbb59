// Device-side results of a Tracker, for an application that reads them on the GPU without a
// copy to the host (needs the Vulkan headers; dytanvo.h alone does not).
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <vector>

#include <dytanvo/dytanvo.h>

namespace dytanvo {

// A dense row-major array in a buffer of the tracker's device (its own or the SharedDevice). The
// buffer lives as long as the Tracker; its contents are those of the last track(), complete when
// track() returns (it waited for them), and overwritten by the next track(). Other tensors share
// the buffer: read only [offset, offset + bytes), and never write.
struct DeviceArray {
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceSize offset = 0, bytes = 0;
  std::vector<std::int64_t> shape;
  bool fp16 = false;  // half floats (Config::fp16), else 32-bit floats
};

// The matching network's flow of the last pair, [2, h/4, w/4] planes (x then y) in units of
// 20 pixels of that grid, before the mask; valid once a pair has been tracked. Throws Error.
DYTANVO_API DeviceArray device_flow(Tracker& tracker);
// The mask the last pose pass read, [h/4, w/4], 1 = dynamic (the cow mask at one pass, the
// segmentation network's binary mask after it). Throws Error.
DYTANVO_API DeviceArray device_mask(Tracker& tracker);

}  // namespace dytanvo
