#include "runtime/context.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <thread>

#include "runtime/error.h"
#include "runtime/host_memory.h"
#include "runtime/kernel.h"

namespace dytanvo::rt {
namespace {

bool supports_fp16_storage(VkPhysicalDevice device, uint32_t api_version) {
  if (api_version < VK_API_VERSION_1_1) return false;
  VkPhysicalDevice16BitStorageFeatures storage16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_16BIT_STORAGE_FEATURES};
  VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  f2.pNext = &storage16;
  vkGetPhysicalDeviceFeatures2(device, &f2);
  for (VkFormat format : {VK_FORMAT_R16_SFLOAT, VK_FORMAT_R16G16B16A16_SFLOAT}) {
    VkFormatProperties fp{};
    vkGetPhysicalDeviceFormatProperties(device, format, &fp);
    if (!(fp.bufferFeatures & VK_FORMAT_FEATURE_UNIFORM_TEXEL_BUFFER_BIT)) return false;
  }
  return storage16.storageBuffer16BitAccess == VK_TRUE;
}

bool has_device_extension(VkPhysicalDevice device, const char* name) {
  uint32_t n = 0;
  if (vkEnumerateDeviceExtensionProperties(device, nullptr, &n, nullptr) != VK_SUCCESS) return false;
  std::vector<VkExtensionProperties> extensions(n);
  if (vkEnumerateDeviceExtensionProperties(device, nullptr, &n, extensions.data()) != VK_SUCCESS) return false;
  for (const auto& e : extensions)
    if (std::strcmp(e.extensionName, name) == 0) return true;
  return false;
}

// Whether device buffers (kDeviceBufferUsage) can be bound to imported host allocations: CPU
// drivers only (see DeviceInfo::host_pointer_import).
bool supports_host_pointer_import(VkPhysicalDevice device, VkPhysicalDeviceType type, uint32_t api_version) {
  if (type != VK_PHYSICAL_DEVICE_TYPE_CPU || api_version < VK_API_VERSION_1_1 ||
      !has_device_extension(device, VK_EXT_EXTERNAL_MEMORY_HOST_EXTENSION_NAME))
    return false;
  VkPhysicalDeviceExternalBufferInfo bi{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_EXTERNAL_BUFFER_INFO};
  bi.usage = kDeviceBufferUsage;
  bi.handleType = VK_EXTERNAL_MEMORY_HANDLE_TYPE_HOST_ALLOCATION_BIT_EXT;
  VkExternalBufferProperties props{VK_STRUCTURE_TYPE_EXTERNAL_BUFFER_PROPERTIES};
  vkGetPhysicalDeviceExternalBufferProperties(device, &bi, &props);
  if (!(props.externalMemoryProperties.externalMemoryFeatures & VK_EXTERNAL_MEMORY_FEATURE_IMPORTABLE_BIT)) return false;
  // The mappings are aligned to 2 MiB; a device asking for more could not take them.
  VkPhysicalDeviceExternalMemoryHostPropertiesEXT host{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_EXTERNAL_MEMORY_HOST_PROPERTIES_EXT};
  VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  p2.pNext = &host;
  vkGetPhysicalDeviceProperties2(device, &p2);
  return host.minImportedHostPointerAlignment > 0 && HugePageMapping::kHugePage % host.minImportedHostPointerAlignment == 0;
}

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

std::string env_or(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::string(v) : fallback;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

const char* type_name(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete GPU";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated GPU";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual GPU";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "CPU";
    default: return "other";
  }
}

int preference(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 0;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 1;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_OTHER: return 3;
    default: return 4;  // CPU implementations such as lavapipe last
  }
}

bool layer_available(const char* name) {
  uint32_t n = 0;
  vkEnumerateInstanceLayerProperties(&n, nullptr);
  std::vector<VkLayerProperties> layers(n);
  vkEnumerateInstanceLayerProperties(&n, layers.data());
  return std::any_of(layers.begin(), layers.end(), [&](const auto& l) { return std::strcmp(l.layerName, name) == 0; });
}

std::filesystem::path default_cache_dir() {
  std::string xdg = env_or("XDG_CACHE_HOME", "");
  if (!xdg.empty()) return std::filesystem::path(xdg) / "dytanvo";
  std::string home = env_or("HOME", "");
  if (!home.empty()) return std::filesystem::path(home) / ".cache" / "dytanvo";
  return {};
}

// Each line of `text` behind two spaces.
std::string indented(const std::string& text) {
  std::string out;
  size_t begin = 0;
  while (begin < text.size()) {
    const size_t end = text.find('\n', begin);
    const size_t stop = end == std::string::npos ? text.size() : end + 1;
    out += "  " + text.substr(begin, stop - begin);
    begin = stop;
  }
  return out;
}

}  // namespace

uint32_t cpu_driver_threads() {
  const char* v = std::getenv("LP_NUM_THREADS");
  const int parsed = v && *v ? std::atoi(v) : 0;
  return parsed > 0 ? uint32_t(parsed) : std::max(1u, std::thread::hardware_concurrency());
}

Context::Context(const ContextOptions& options) {
  const bool validation = options.validation || env_or("DYTANVO_VALIDATION", "0") == "1";
  create_instance(validation);
  // Messages name where the choice came from: the caller's option, or the environment.
  const std::string wanted = options.device.empty() ? env_or("DYTANVO_DEVICE", "") : options.device;
  choose_device(wanted, (options.device.empty() ? "DYTANVO_DEVICE=" : "device ") + wanted, options.verbose);
  create_device();
  load_pipeline_cache(options.cache_dir);
  if (options.max_buffer_bytes > 0)
    info_.max_storage_buffer_range = std::min<uint64_t>(info_.max_storage_buffer_range, options.max_buffer_bytes);
}

Context::Context(const ExternalDevice& device, const ContextOptions& options) {
  if (!device.instance || !device.physical_device || !device.device || !device.queue)
    throw RuntimeError("ExternalDevice: instance, physical_device, device and queue must all be given");
  owns_device_ = false;
  instance_ = device.instance;
  physical_ = device.physical_device;
  describe_device();
  info_.fp16_storage = info_.fp16_storage && device.storage_buffer_16bit;
  info_.shader_int64 = info_.shader_int64 && device.shader_int64;
  info_.host_pointer_import = info_.host_pointer_import && device.external_memory_host;
  resolve_tuning();  // from what the application enabled
  if (options.verbose)
    std::fprintf(stderr, "dytanvo: the application's device: %s (%s, %s), subgroup %u\ndytanvo: tuning (docs/tuning.md):\n%s",
                 info_.name.c_str(), info_.type.c_str(), info_.driver.c_str(), info_.subgroup_size,
                 indented(tuning_.describe()).c_str());
  uint32_t n = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physical_, &n, nullptr);
  std::vector<VkQueueFamilyProperties> families(n);
  vkGetPhysicalDeviceQueueFamilyProperties(physical_, &n, families.data());
  if (device.queue_family >= n || !(families[device.queue_family].queueFlags & VK_QUEUE_COMPUTE_BIT))
    throw RuntimeError("ExternalDevice: queue family " + std::to_string(device.queue_family) + " of " + info_.name +
                       " has no compute support (" + std::to_string(n) + " families)");
  queue_family_ = device.queue_family;
  info_.timestamps = families[queue_family_].timestampValidBits > 0 && info_.timestamp_period_ns > 0;
  device_ = device.device;
  queue_ = device.queue;
  if (info_.host_pointer_import) load_host_pointer_import();
  create_command_pool();
  load_pipeline_cache(options.cache_dir);
  if (options.max_buffer_bytes > 0)
    info_.max_storage_buffer_range = std::min<uint64_t>(info_.max_storage_buffer_range, options.max_buffer_bytes);
}

Context::~Context() {
  if (device_) {
    // On a shared device only this context's work is waited for (its queue), and only its objects go.
    if (owns_device_) vkDeviceWaitIdle(device_);
    else vkQueueWaitIdle(queue_);
    save_pipeline_cache();
    kernels_.clear();
    if (pipeline_cache_) vkDestroyPipelineCache(device_, pipeline_cache_, nullptr);
    if (command_pool_) vkDestroyCommandPool(device_, command_pool_, nullptr);
    if (owns_device_) vkDestroyDevice(device_, nullptr);
  }
  if (!owns_device_) return;
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
  }
  if (instance_) vkDestroyInstance(instance_, nullptr);
}

VKAPI_ATTR VkBool32 VKAPI_CALL Context::on_debug_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                        VkDebugUtilsMessageTypeFlagsEXT,
                                                        const VkDebugUtilsMessengerCallbackDataEXT* data, void* self) {
  if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
    static_cast<Context*>(self)->validation_messages_++;
    std::fprintf(stderr, "[vulkan validation] %s\n", data && data->pMessage ? data->pMessage : "(no message)");
  }
  return VK_FALSE;
}

void Context::create_instance(bool validation) {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "dytanvo";
  app.pEngineName = "dytanvo-runtime";
  app.apiVersion = VK_API_VERSION_1_1;

  std::vector<const char*> layers, extensions;
  if (validation) {
    if (!layer_available(kValidationLayer))
      throw RuntimeError(std::string("validation requested (DYTANVO_VALIDATION=1) but ") + kValidationLayer +
                         " is not installed; on Debian: apt-get install vulkan-validationlayers");
    layers.push_back(kValidationLayer);
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  }
  VkInstanceCreateInfo ci{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ci.pApplicationInfo = &app;
  ci.enabledLayerCount = static_cast<uint32_t>(layers.size());
  ci.ppEnabledLayerNames = layers.data();
  ci.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  ci.ppEnabledExtensionNames = extensions.data();
  VkResult r = vkCreateInstance(&ci, nullptr, &instance_);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED)
    throw RuntimeError(
        "no Vulkan 1.1 implementation found (vkCreateInstance: " + std::string(vk_result_name(r)) +
        "); looked for any Vulkan ICD. For CPU execution install Mesa's lavapipe: apt-get install mesa-vulkan-drivers");
  vk_check(r, "vkCreateInstance");

  if (validation) {
    VkDebugUtilsMessengerCreateInfoEXT mi{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    mi.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    mi.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                     VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    mi.pfnUserCallback = &Context::on_debug_message;
    mi.pUserData = this;
    auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
    if (!create) throw RuntimeError("vkCreateDebugUtilsMessengerEXT is unavailable although validation was requested");
    vk_check(create(instance_, &mi, nullptr, &messenger_), "vkCreateDebugUtilsMessengerEXT");
  }
}

void Context::choose_device(const std::string& wanted, const std::string& source, bool verbose) {
  uint32_t n = 0;
  vk_check(vkEnumeratePhysicalDevices(instance_, &n, nullptr), "vkEnumeratePhysicalDevices");
  if (n == 0)
    throw RuntimeError(
        "no Vulkan device found (looked for a discrete GPU, an integrated GPU or lavapipe); for CPU execution "
        "install Mesa's lavapipe: apt-get install mesa-vulkan-drivers");
  std::vector<VkPhysicalDevice> devices(n);
  vk_check(vkEnumeratePhysicalDevices(instance_, &n, devices.data()), "vkEnumeratePhysicalDevices");
  std::vector<VkPhysicalDeviceProperties> props(n);
  for (uint32_t i = 0; i < n; ++i) vkGetPhysicalDeviceProperties(devices[i], &props[i]);

  int chosen = -1;
  if (!wanted.empty()) {
    char* end = nullptr;
    long index = std::strtol(wanted.c_str(), &end, 10);
    if (end && *end == '\0') {
      if (index < 0 || index >= static_cast<long>(n))
        throw RuntimeError(source + ": no device with that index (" + std::to_string(n) + " found)");
      chosen = static_cast<int>(index);
    } else {
      for (uint32_t i = 0; i < n && chosen < 0; ++i)
        if (lower(props[i].deviceName).find(lower(wanted)) != std::string::npos) chosen = static_cast<int>(i);
      if (chosen < 0) {
        std::string names;
        for (uint32_t i = 0; i < n; ++i) names += "\n  " + std::to_string(i) + ": " + props[i].deviceName;
        throw RuntimeError(source + ": no device name contains it; devices:" + names);
      }
    }
  } else {
    chosen = 0;
    for (uint32_t i = 1; i < n; ++i)
      if (preference(props[i].deviceType) < preference(props[chosen].deviceType)) chosen = static_cast<int>(i);
  }
  physical_ = devices[chosen];
  describe_device();
  resolve_tuning();
  if (verbose)
    std::fprintf(stderr, "dytanvo: device %d of %u: %s (%s, %s), subgroup %u\n", chosen, n, info_.name.c_str(),
                 info_.type.c_str(), info_.driver.c_str(), info_.subgroup_size);
  if (verbose) std::fprintf(stderr, "dytanvo: tuning (docs/tuning.md):\n%s", indented(tuning_.describe()).c_str());
}

void Context::describe_device() {
  VkPhysicalDeviceProperties p{};
  vkGetPhysicalDeviceProperties(physical_, &p);

  VkPhysicalDeviceSubgroupProperties subgroup{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
  // The driver-properties struct is core only from Vulkan 1.2; chaining it on older devices is invalid.
  if (p.apiVersion >= VK_API_VERSION_1_2) subgroup.pNext = &driver;
  VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  p2.pNext = &subgroup;
  vkGetPhysicalDeviceProperties2(physical_, &p2);

  info_.name = p.deviceName;
  info_.driver = subgroup.pNext ? std::string(driver.driverName) + " " + driver.driverInfo
                                 : "driver version " + std::to_string(p.driverVersion);
  info_.type = type_name(p.deviceType);
  info_.vendor_id = p.vendorID;
  info_.device_id = p.deviceID;
  info_.subgroup_size = subgroup.subgroupSize;
  info_.subgroup_shuffle = (subgroup.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT) != 0 &&
                           (subgroup.supportedOperations & VK_SUBGROUP_FEATURE_SHUFFLE_BIT) != 0;
  info_.subgroup_ballot = (subgroup.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT) != 0 &&
                          (subgroup.supportedOperations & VK_SUBGROUP_FEATURE_BALLOT_BIT) != 0;
  info_.max_workgroup_invocations = p.limits.maxComputeWorkGroupInvocations;
  info_.max_storage_buffer_range = p.limits.maxStorageBufferRange;
  info_.max_texel_buffer_elements = p.limits.maxTexelBufferElements;
  info_.timestamp_period_ns = p.limits.timestampPeriod;
  info_.fp16_storage = supports_fp16_storage(physical_, p.apiVersion);
  VkPhysicalDeviceFeatures features{};
  vkGetPhysicalDeviceFeatures(physical_, &features);
  info_.shader_int64 = features.shaderInt64 == VK_TRUE;
  info_.host_pointer_import = supports_host_pointer_import(physical_, p.deviceType, p.apiVersion);
  vkGetPhysicalDeviceMemoryProperties(physical_, &memory_);
}

void Context::resolve_tuning() {
  tuning_ = Tuning::from_environment(info_);
  info_.host_pointer_import = info_.host_pointer_import && tuning_.huge_pages;
}

void Context::create_device() {
  uint32_t n = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physical_, &n, nullptr);
  std::vector<VkQueueFamilyProperties> families(n);
  vkGetPhysicalDeviceQueueFamilyProperties(physical_, &n, families.data());
  int family = -1;
  for (uint32_t i = 0; i < n; ++i)
    if (families[i].queueFlags & VK_QUEUE_COMPUTE_BIT) {
      // Prefer a family that can also time dispatches.
      if (family < 0 || (families[i].timestampValidBits && !families[family].timestampValidBits))
        family = static_cast<int>(i);
    }
  if (family < 0) throw RuntimeError("device " + info_.name + " has no compute queue");
  queue_family_ = static_cast<uint32_t>(family);
  info_.timestamps = families[family].timestampValidBits > 0 && info_.timestamp_period_ns > 0;

  float priority = 1.0f;
  VkDeviceQueueCreateInfo qi{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  qi.queueFamilyIndex = queue_family_;
  qi.queueCount = 1;
  qi.pQueuePriorities = &priority;
  VkDeviceCreateInfo di{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  VkPhysicalDevice16BitStorageFeatures storage16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_16BIT_STORAGE_FEATURES};
  storage16.storageBuffer16BitAccess = VK_TRUE;
  if (info_.fp16_storage) di.pNext = &storage16;
  di.queueCreateInfoCount = 1;
  di.pQueueCreateInfos = &qi;
  VkPhysicalDeviceFeatures enabled{};
  enabled.shaderInt64 = info_.shader_int64 ? VK_TRUE : VK_FALSE;
  di.pEnabledFeatures = &enabled;
  const char* host_import = VK_EXT_EXTERNAL_MEMORY_HOST_EXTENSION_NAME;
  if (info_.host_pointer_import) {
    di.enabledExtensionCount = 1;
    di.ppEnabledExtensionNames = &host_import;
  }
  vk_check(vkCreateDevice(physical_, &di, nullptr, &device_), "vkCreateDevice(" + info_.name + ")");
  vkGetDeviceQueue(device_, queue_family_, 0, &queue_);
  if (info_.host_pointer_import) load_host_pointer_import();
  create_command_pool();
}

void Context::load_host_pointer_import() {
  get_host_pointer_properties_ = reinterpret_cast<PFN_vkGetMemoryHostPointerPropertiesEXT>(
      vkGetDeviceProcAddr(device_, "vkGetMemoryHostPointerPropertiesEXT"));
  if (!get_host_pointer_properties_) info_.host_pointer_import = false;
}

void Context::create_command_pool() {
  VkCommandPoolCreateInfo pi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pi.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pi.queueFamilyIndex = queue_family_;
  vk_check(vkCreateCommandPool(device_, &pi, nullptr, &command_pool_), "vkCreateCommandPool");
}

void Context::load_pipeline_cache(const std::string& cache_dir) {
  std::vector<char> blob;
  if (cache_dir != "none") {
    std::filesystem::path dir = cache_dir.empty() ? default_cache_dir() : std::filesystem::path(cache_dir);
    if (!dir.empty()) {
      char name[96];
      std::snprintf(name, sizeof name, "pipelines-%04x-%04x.bin", info_.vendor_id, info_.device_id);
      cache_file_ = dir / name;
      std::ifstream in(cache_file_, std::ios::binary);
      if (in) blob.assign(std::istreambuf_iterator<char>(in), {});
    }
  }
  // A cache from another driver build is rejected by the header check below, not trusted.
  VkPhysicalDeviceProperties p{};
  vkGetPhysicalDeviceProperties(physical_, &p);
  if (blob.size() < 16 + VK_UUID_SIZE || std::memcmp(blob.data() + 16, p.pipelineCacheUUID, VK_UUID_SIZE) != 0)
    blob.clear();
  VkPipelineCacheCreateInfo ci{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
  ci.initialDataSize = blob.size();
  ci.pInitialData = blob.empty() ? nullptr : blob.data();
  vk_check(vkCreatePipelineCache(device_, &ci, nullptr, &pipeline_cache_), "vkCreatePipelineCache");
}

void Context::save_pipeline_cache() const {
  if (cache_file_.empty() || !pipeline_cache_) return;
  size_t size = 0;
  if (vkGetPipelineCacheData(device_, pipeline_cache_, &size, nullptr) != VK_SUCCESS || size == 0) return;
  std::vector<char> blob(size);
  if (vkGetPipelineCacheData(device_, pipeline_cache_, &size, blob.data()) != VK_SUCCESS) return;
  std::error_code ec;
  std::filesystem::create_directories(cache_file_.parent_path(), ec);
  // Write then rename, so a concurrent reader never sees half a file.
  auto tmp = cache_file_;
  tmp += ".tmp" + std::to_string(reinterpret_cast<uintptr_t>(this));
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return;  // the cache is an optimisation; an unwritable folder is not an error
    out.write(blob.data(), static_cast<std::streamsize>(size));
  }
  std::filesystem::rename(tmp, cache_file_, ec);
}

uint32_t Context::memory_type(uint32_t type_bits, VkMemoryPropertyFlags wanted, VkMemoryPropertyFlags fallback) const {
  for (VkMemoryPropertyFlags flags : {wanted, fallback})
    for (uint32_t i = 0; i < memory_.memoryTypeCount; ++i)
      if ((type_bits & (1u << i)) && (memory_.memoryTypes[i].propertyFlags & flags) == flags) return i;
  throw RuntimeError("device " + info_.name + " has no suitable memory type");
}

uint32_t Context::host_pointer_memory_types(void* pointer) const {
  if (!get_host_pointer_properties_) throw RuntimeError("device " + info_.name + " does not import host memory");
  VkMemoryHostPointerPropertiesEXT props{VK_STRUCTURE_TYPE_MEMORY_HOST_POINTER_PROPERTIES_EXT};
  vk_check(get_host_pointer_properties_(device_, VK_EXTERNAL_MEMORY_HANDLE_TYPE_HOST_ALLOCATION_BIT_EXT, pointer, &props),
           "vkGetMemoryHostPointerPropertiesEXT");
  return props.memoryTypeBits;
}

const Kernel& Context::kernel(const KernelDesc& desc) {
  const std::string key = desc.key();
  auto it = kernels_.find(key);
  if (it == kernels_.end()) it = kernels_.emplace(key, std::make_unique<Kernel>(device_, pipeline_cache_, desc)).first;
  return *it->second;
}

VkCommandBuffer Context::allocate_command_buffer() const {
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = command_pool_;
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  VkCommandBuffer cb = VK_NULL_HANDLE;
  vk_check(vkAllocateCommandBuffers(device_, &ai, &cb), "vkAllocateCommandBuffers");
  return cb;
}

VkCommandBuffer Context::begin_one_shot() {
  VkCommandBuffer cb = allocate_command_buffer();
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  vk_check(vkBeginCommandBuffer(cb, &bi), "vkBeginCommandBuffer");
  return cb;
}

void Context::end_one_shot(VkCommandBuffer cb) {
  vk_check(vkEndCommandBuffer(cb), "vkEndCommandBuffer");
  try {
    submit_and_wait({cb});
  } catch (...) {
    vkFreeCommandBuffers(device_, command_pool_, 1, &cb);
    throw;
  }
  vkFreeCommandBuffers(device_, command_pool_, 1, &cb);
}

void Context::submit_and_wait(const std::vector<VkCommandBuffer>& cbs) const {
  VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  VkFence fence = VK_NULL_HANDLE;
  vk_check(vkCreateFence(device_, &fi, nullptr, &fence), "vkCreateFence");
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = static_cast<uint32_t>(cbs.size());
  si.pCommandBuffers = cbs.data();
  ++submissions_;
  VkResult r = vkQueueSubmit(queue_, 1, &si, fence);
  if (r == VK_SUCCESS) r = vkWaitForFences(device_, 1, &fence, VK_TRUE, UINT64_MAX);
  vkDestroyFence(device_, fence, nullptr);
  vk_check(r, "vkQueueSubmit/vkWaitForFences");
}

}  // namespace dytanvo::rt
