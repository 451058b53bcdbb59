// A Vulkan layer for tests: it makes the device fail the ways real devices do and lavapipe never
// does, so the command's handling of those faults can be tested on lavapipe with the validation
// layer on. Enabled by VK_INSTANCE_LAYERS=VK_LAYER_DYTANVO_fault_injection (with its manifest on
// VK_LAYER_PATH) and driven by the environment:
//   DYTANVO_FAULT_HEAP_MIB=N      every memory heap reports N MiB, and allocations that would take
//                                 the device past N MiB in all fail with VK_ERROR_OUT_OF_DEVICE_MEMORY
//   DYTANVO_FAULT_LOSE_AT_WAIT=K  the K-th vkWaitForFences (counted from 1) waits for the work and
//                                 then reports VK_ERROR_DEVICE_LOST, as does every submit after it
//   DYTANVO_FAULT_NO_DEVICES=1    the instance lists no physical device
//   DYTANVO_FAULT_LOG=FILE        one line per allocation, free, refusal and fence wait
// Everything else passes straight through to the next layer or the driver.
#include <vulkan/vk_layer.h>
#include <vulkan/vulkan.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <unordered_map>

namespace {

struct Settings {
  VkDeviceSize heap_bytes = 0;  // 0: heaps as the driver reports them
  long lose_at_wait = 0;        // 0: the device is never lost
  bool no_devices = false;
  FILE* log = nullptr;

  Settings() {
    if (const char* v = std::getenv("DYTANVO_FAULT_HEAP_MIB")) heap_bytes = VkDeviceSize(std::strtoull(v, nullptr, 10)) << 20;
    if (const char* v = std::getenv("DYTANVO_FAULT_LOSE_AT_WAIT")) lose_at_wait = std::strtol(v, nullptr, 10);
    if (const char* v = std::getenv("DYTANVO_FAULT_NO_DEVICES")) no_devices = std::strcmp(v, "1") == 0;
    if (const char* v = std::getenv("DYTANVO_FAULT_LOG")) log = std::fopen(v, "a");
  }
};

const Settings& settings() {
  static const Settings s;
  return s;
}

struct InstanceTable {
  PFN_vkGetInstanceProcAddr next_gipa = nullptr;
  PFN_vkDestroyInstance destroy = nullptr;
  PFN_vkEnumeratePhysicalDevices enumerate = nullptr;
  PFN_vkGetPhysicalDeviceMemoryProperties memory_properties = nullptr;
  PFN_vkGetPhysicalDeviceMemoryProperties2 memory_properties2 = nullptr;
};

struct DeviceTable {
  PFN_vkGetDeviceProcAddr next_gdpa = nullptr;
  PFN_vkDestroyDevice destroy = nullptr;
  PFN_vkAllocateMemory allocate = nullptr;
  PFN_vkFreeMemory free = nullptr;
  PFN_vkWaitForFences wait_for_fences = nullptr;
  PFN_vkQueueSubmit queue_submit = nullptr;
};

// Dispatchable handles (instance and its physical devices; device and its queues) start with the
// loader's dispatch pointer, which identifies their instance or device.
void* key_of(const void* handle) { return *static_cast<void* const*>(handle); }

struct State {
  std::mutex mutex;
  std::unordered_map<void*, InstanceTable> instances;
  std::unordered_map<void*, DeviceTable> devices;
  std::unordered_map<VkDeviceMemory, VkDeviceSize> allocations;
  VkDeviceSize live_bytes = 0;
  long waits = 0;
  bool lost = false;
};

State& state() {
  static State s;
  return s;
}

void log_line(const char* event, VkDeviceSize bytes) {
  const Settings& s = settings();
  if (!s.log) return;
  std::fprintf(s.log, "%s %llu live %llu wait %ld\n", event, static_cast<unsigned long long>(bytes),
               static_cast<unsigned long long>(state().live_bytes), state().waits);
  std::fflush(s.log);
}

InstanceTable instance_table(const void* handle) {
  std::lock_guard lock(state().mutex);
  return state().instances.at(key_of(handle));
}

DeviceTable device_table(const void* handle) {
  std::lock_guard lock(state().mutex);
  return state().devices.at(key_of(handle));
}

template <typename Info>
Info* find_link(const void* chain, VkStructureType type) {
  auto* info = static_cast<Info*>(const_cast<void*>(chain));
  while (info && !(info->sType == type && info->function == VK_LAYER_LINK_INFO)) info = static_cast<Info*>(const_cast<void*>(info->pNext));
  return info;
}

VKAPI_ATTR VkResult VKAPI_CALL CreateInstance(const VkInstanceCreateInfo* info, const VkAllocationCallbacks* allocator,
                                              VkInstance* instance) {
  auto* link = find_link<VkLayerInstanceCreateInfo>(info->pNext, VK_STRUCTURE_TYPE_LOADER_INSTANCE_CREATE_INFO);
  if (!link) return VK_ERROR_INITIALIZATION_FAILED;
  const PFN_vkGetInstanceProcAddr next = link->u.pLayerInfo->pfnNextGetInstanceProcAddr;
  link->u.pLayerInfo = link->u.pLayerInfo->pNext;
  auto create = reinterpret_cast<PFN_vkCreateInstance>(next(VK_NULL_HANDLE, "vkCreateInstance"));
  const VkResult r = create(info, allocator, instance);
  if (r != VK_SUCCESS) return r;
  InstanceTable t;
  t.next_gipa = next;
  t.destroy = reinterpret_cast<PFN_vkDestroyInstance>(next(*instance, "vkDestroyInstance"));
  t.enumerate = reinterpret_cast<PFN_vkEnumeratePhysicalDevices>(next(*instance, "vkEnumeratePhysicalDevices"));
  t.memory_properties = reinterpret_cast<PFN_vkGetPhysicalDeviceMemoryProperties>(next(*instance, "vkGetPhysicalDeviceMemoryProperties"));
  t.memory_properties2 = reinterpret_cast<PFN_vkGetPhysicalDeviceMemoryProperties2>(next(*instance, "vkGetPhysicalDeviceMemoryProperties2"));
  if (!t.memory_properties2)  // a Vulkan 1.0 instance may have only the KHR spelling
    t.memory_properties2 = reinterpret_cast<PFN_vkGetPhysicalDeviceMemoryProperties2>(next(*instance, "vkGetPhysicalDeviceMemoryProperties2KHR"));
  std::lock_guard lock(state().mutex);
  state().instances[key_of(*instance)] = t;
  return VK_SUCCESS;
}

VKAPI_ATTR void VKAPI_CALL DestroyInstance(VkInstance instance, const VkAllocationCallbacks* allocator) {
  const InstanceTable t = instance_table(instance);
  t.destroy(instance, allocator);
  std::lock_guard lock(state().mutex);
  state().instances.erase(key_of(instance));
}

VKAPI_ATTR VkResult VKAPI_CALL EnumeratePhysicalDevices(VkInstance instance, uint32_t* count, VkPhysicalDevice* devices) {
  if (!settings().no_devices) return instance_table(instance).enumerate(instance, count, devices);
  *count = 0;
  return VK_SUCCESS;
}

void shrink_heaps(VkPhysicalDeviceMemoryProperties& p) {
  if (settings().heap_bytes == 0) return;
  for (uint32_t i = 0; i < p.memoryHeapCount; ++i)
    if (p.memoryHeaps[i].size > settings().heap_bytes) p.memoryHeaps[i].size = settings().heap_bytes;
}

VKAPI_ATTR void VKAPI_CALL GetPhysicalDeviceMemoryProperties(VkPhysicalDevice physical, VkPhysicalDeviceMemoryProperties* p) {
  instance_table(physical).memory_properties(physical, p);
  shrink_heaps(*p);
}

VKAPI_ATTR void VKAPI_CALL GetPhysicalDeviceMemoryProperties2(VkPhysicalDevice physical, VkPhysicalDeviceMemoryProperties2* p) {
  instance_table(physical).memory_properties2(physical, p);
  shrink_heaps(p->memoryProperties);
}

VKAPI_ATTR VkResult VKAPI_CALL CreateDevice(VkPhysicalDevice physical, const VkDeviceCreateInfo* info,
                                            const VkAllocationCallbacks* allocator, VkDevice* device) {
  auto* link = find_link<VkLayerDeviceCreateInfo>(info->pNext, VK_STRUCTURE_TYPE_LOADER_DEVICE_CREATE_INFO);
  if (!link) return VK_ERROR_INITIALIZATION_FAILED;
  const PFN_vkGetInstanceProcAddr next_gipa = link->u.pLayerInfo->pfnNextGetInstanceProcAddr;
  const PFN_vkGetDeviceProcAddr next_gdpa = link->u.pLayerInfo->pfnNextGetDeviceProcAddr;
  link->u.pLayerInfo = link->u.pLayerInfo->pNext;
  // A physical device shares its instance's dispatch pointer.
  VkInstance instance = VK_NULL_HANDLE;
  {
    std::lock_guard lock(state().mutex);
    if (state().instances.count(key_of(physical))) instance = reinterpret_cast<VkInstance>(physical);
  }
  auto create = reinterpret_cast<PFN_vkCreateDevice>(next_gipa(instance, "vkCreateDevice"));
  const VkResult r = create(physical, info, allocator, device);
  if (r != VK_SUCCESS) return r;
  DeviceTable t;
  t.next_gdpa = next_gdpa;
  t.destroy = reinterpret_cast<PFN_vkDestroyDevice>(next_gdpa(*device, "vkDestroyDevice"));
  t.allocate = reinterpret_cast<PFN_vkAllocateMemory>(next_gdpa(*device, "vkAllocateMemory"));
  t.free = reinterpret_cast<PFN_vkFreeMemory>(next_gdpa(*device, "vkFreeMemory"));
  t.wait_for_fences = reinterpret_cast<PFN_vkWaitForFences>(next_gdpa(*device, "vkWaitForFences"));
  t.queue_submit = reinterpret_cast<PFN_vkQueueSubmit>(next_gdpa(*device, "vkQueueSubmit"));
  std::lock_guard lock(state().mutex);
  state().devices[key_of(*device)] = t;
  return VK_SUCCESS;
}

VKAPI_ATTR void VKAPI_CALL DestroyDevice(VkDevice device, const VkAllocationCallbacks* allocator) {
  const DeviceTable t = device_table(device);
  t.destroy(device, allocator);
  std::lock_guard lock(state().mutex);
  state().devices.erase(key_of(device));
  log_line("device-destroyed", 0);
}

VKAPI_ATTR VkResult VKAPI_CALL AllocateMemory(VkDevice device, const VkMemoryAllocateInfo* info,
                                              const VkAllocationCallbacks* allocator, VkDeviceMemory* memory) {
  const DeviceTable t = device_table(device);
  {
    std::lock_guard lock(state().mutex);
    const VkDeviceSize budget = settings().heap_bytes;
    if (budget > 0 && state().live_bytes + info->allocationSize > budget) {
      log_line("refused", info->allocationSize);
      return VK_ERROR_OUT_OF_DEVICE_MEMORY;
    }
  }
  const VkResult r = t.allocate(device, info, allocator, memory);
  if (r != VK_SUCCESS) return r;
  std::lock_guard lock(state().mutex);
  state().allocations[*memory] = info->allocationSize;
  state().live_bytes += info->allocationSize;
  log_line("alloc", info->allocationSize);
  return VK_SUCCESS;
}

VKAPI_ATTR void VKAPI_CALL FreeMemory(VkDevice device, VkDeviceMemory memory, const VkAllocationCallbacks* allocator) {
  const DeviceTable t = device_table(device);
  t.free(device, memory, allocator);
  if (memory == VK_NULL_HANDLE) return;
  std::lock_guard lock(state().mutex);
  const auto it = state().allocations.find(memory);
  if (it == state().allocations.end()) return;
  state().live_bytes -= it->second;
  log_line("free", it->second);
  state().allocations.erase(it);
}

VKAPI_ATTR VkResult VKAPI_CALL WaitForFences(VkDevice device, uint32_t count, const VkFence* fences, VkBool32 all,
                                             uint64_t timeout) {
  const DeviceTable t = device_table(device);
  const VkResult r = t.wait_for_fences(device, count, fences, all, timeout);  // the work finishes either way
  std::lock_guard lock(state().mutex);
  ++state().waits;
  const long lose_at = settings().lose_at_wait;
  if (lose_at > 0 && state().waits >= lose_at) state().lost = true;
  log_line(state().lost ? "wait-lost" : "wait", 0);
  return state().lost ? VK_ERROR_DEVICE_LOST : r;
}

VKAPI_ATTR VkResult VKAPI_CALL QueueSubmit(VkQueue queue, uint32_t count, const VkSubmitInfo* submits, VkFence fence) {
  {
    std::lock_guard lock(state().mutex);
    if (state().lost) return VK_ERROR_DEVICE_LOST;
  }
  return device_table(queue).queue_submit(queue, count, submits, fence);
}

PFN_vkVoidFunction device_function(const char* name);

VKAPI_ATTR PFN_vkVoidFunction VKAPI_CALL GetDeviceProcAddr(VkDevice device, const char* name) {
  if (PFN_vkVoidFunction f = device_function(name)) return f;
  return device_table(device).next_gdpa(device, name);
}

struct Entry {
  const char* name;
  PFN_vkVoidFunction function;
};

template <size_t N>
PFN_vkVoidFunction lookup(const Entry (&entries)[N], const char* name) {
  for (const Entry& e : entries)
    if (std::strcmp(name, e.name) == 0) return e.function;
  return nullptr;
}

PFN_vkVoidFunction device_function(const char* name) {
  static const Entry entries[] = {
      {"vkGetDeviceProcAddr", reinterpret_cast<PFN_vkVoidFunction>(GetDeviceProcAddr)},
      {"vkDestroyDevice", reinterpret_cast<PFN_vkVoidFunction>(DestroyDevice)},
      {"vkAllocateMemory", reinterpret_cast<PFN_vkVoidFunction>(AllocateMemory)},
      {"vkFreeMemory", reinterpret_cast<PFN_vkVoidFunction>(FreeMemory)},
      {"vkWaitForFences", reinterpret_cast<PFN_vkVoidFunction>(WaitForFences)},
      {"vkQueueSubmit", reinterpret_cast<PFN_vkVoidFunction>(QueueSubmit)},
  };
  return lookup(entries, name);
}

VKAPI_ATTR PFN_vkVoidFunction VKAPI_CALL GetInstanceProcAddr(VkInstance instance, const char* name) {
  static const Entry entries[] = {
      {"vkGetInstanceProcAddr", reinterpret_cast<PFN_vkVoidFunction>(GetInstanceProcAddr)},
      {"vkCreateInstance", reinterpret_cast<PFN_vkVoidFunction>(CreateInstance)},
      {"vkDestroyInstance", reinterpret_cast<PFN_vkVoidFunction>(DestroyInstance)},
      {"vkEnumeratePhysicalDevices", reinterpret_cast<PFN_vkVoidFunction>(EnumeratePhysicalDevices)},
      {"vkCreateDevice", reinterpret_cast<PFN_vkVoidFunction>(CreateDevice)},
      {"vkGetPhysicalDeviceMemoryProperties", reinterpret_cast<PFN_vkVoidFunction>(GetPhysicalDeviceMemoryProperties)},
      {"vkGetPhysicalDeviceMemoryProperties2", reinterpret_cast<PFN_vkVoidFunction>(GetPhysicalDeviceMemoryProperties2)},
      {"vkGetPhysicalDeviceMemoryProperties2KHR", reinterpret_cast<PFN_vkVoidFunction>(GetPhysicalDeviceMemoryProperties2)},
  };
  if (PFN_vkVoidFunction f = lookup(entries, name)) return f;
  if (PFN_vkVoidFunction f = device_function(name)) return f;
  if (instance == VK_NULL_HANDLE) return nullptr;
  return instance_table(instance).next_gipa(instance, name);
}

}  // namespace

extern "C" __attribute__((visibility("default"))) VKAPI_ATTR VkResult VKAPI_CALL
vkNegotiateLoaderLayerInterfaceVersion(VkNegotiateLayerInterface* version) {
  if (version->loaderLayerInterfaceVersion < 2) return VK_ERROR_INITIALIZATION_FAILED;
  version->loaderLayerInterfaceVersion = 2;
  version->pfnGetInstanceProcAddr = GetInstanceProcAddr;
  version->pfnGetDeviceProcAddr = GetDeviceProcAddr;
  version->pfnGetPhysicalDeviceProcAddr = nullptr;
  return VK_SUCCESS;
}
