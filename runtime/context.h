// The Vulkan instance, the chosen device and its compute queue, and the pipeline cache.
// Knows nothing about networks: everything above builds on Context + Kernel + Program.
#pragma once

#include <vulkan/vulkan.h>

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "runtime/tuning.h"

namespace dytanvo::rt {

class Kernel;
struct KernelDesc;

// What a device buffer is created for: tensors bound as storage buffers and texel buffers, and
// copies to and from staging buffers.
constexpr VkBufferUsageFlags kDeviceBufferUsage = VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT |
                                                  VK_BUFFER_USAGE_STORAGE_BUFFER_BIT |
                                                  VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT;

struct ContextOptions {
  // Device choice: an index into the enumeration or a case-insensitive name substring.
  // Empty: $DYTANVO_DEVICE, else discrete GPU, integrated GPU, other, CPU (lavapipe).
  std::string device;
  // Enables VK_LAYER_KHRONOS_validation with a debug messenger; also on with
  // $DYTANVO_VALIDATION=1.
  bool validation = false;
  bool verbose = false;
  // Where the pipeline cache is kept; empty: $XDG_CACHE_HOME/dytanvo or ~/.cache/dytanvo.
  // "none" disables the on-disk cache.
  std::string cache_dir;
  // Caps the size of one buffer below the device's maxStorageBufferRange (0: no cap); tests use
  // it to exercise the splitting of constants over several buffers.
  uint64_t max_buffer_bytes = 0;
};

// A device the application created and keeps (a renderer or camera pipeline sharing its GPU): the
// context uses it, never destroys it, and uses the optional features only where the application
// says it enabled them. The application must not use `queue` while the context submits to it.
struct ExternalDevice {
  VkInstance instance = VK_NULL_HANDLE;
  VkPhysicalDevice physical_device = VK_NULL_HANDLE;
  VkDevice device = VK_NULL_HANDLE;
  uint32_t queue_family = 0;  // must support compute
  VkQueue queue = VK_NULL_HANDLE;
  bool storage_buffer_16bit = false;  // VkPhysicalDevice16BitStorageFeatures::storageBuffer16BitAccess enabled
  bool shader_int64 = false;          // VkPhysicalDeviceFeatures::shaderInt64 enabled
  bool external_memory_host = false;  // VK_EXT_external_memory_host enabled (CPU drivers gain from it)
};

// The threads a CPU driver runs workgroups on: lavapipe's LP_NUM_THREADS (read at each call, as
// lavapipe reads it when its device is created), else one per core. Programs use the count their
// context's Tuning took when the device was chosen.
uint32_t cpu_driver_threads();

struct DeviceInfo {
  std::string name;
  std::string driver;
  std::string type;  // "discrete GPU", "integrated GPU", "CPU", ...
  uint32_t vendor_id = 0, device_id = 0;
  uint32_t subgroup_size = 0;
  bool subgroup_shuffle = false;  // subgroupShuffle in compute shaders
  bool subgroup_ballot = false;   // subgroupBroadcastFirst & co. in compute shaders
  uint32_t max_workgroup_invocations = 0;
  uint64_t max_storage_buffer_range = 0;
  uint64_t max_texel_buffer_elements = 0;
  float timestamp_period_ns = 0;
  bool timestamps = false;
  // fp16 storage programs: 16-bit storage-buffer access plus R16F and RGBA16F uniform texel buffers.
  bool fp16_storage = false;
  // 64-bit integers in shaders (shaderInt64), enabled where supported: the _wide shader variants
  // store pairs of floats as one 64-bit value (see shaders/CMakeLists.txt).
  bool shader_int64 = false;
  // Device buffers of kHostImportMinBytes and more live in host memory the runtime maps with
  // huge pages and imports (VK_EXT_external_memory_host; see host_memory.h): CPU drivers only,
  // where device memory is host memory anyway. DYTANVO_HUGE_PAGES=0 turns it off.
  bool host_pointer_import = false;
  bool is_cpu() const { return type == "CPU"; }
};

class Context {
 public:
  explicit Context(const ContextOptions& options = {});
  // On the application's device (options.device and options.validation do not apply).
  Context(const ExternalDevice& device, const ContextOptions& options);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  VkDevice device() const { return device_; }
  VkPhysicalDevice physical_device() const { return physical_; }
  VkQueue queue() const { return queue_; }
  uint32_t queue_family() const { return queue_family_; }
  VkCommandPool command_pool() const { return command_pool_; }
  VkPipelineCache pipeline_cache() const { return pipeline_cache_; }
  const DeviceInfo& info() const { return info_; }
  // The device's tuning, resolved when it was chosen (see tuning.h).
  const Tuning& tuning() const { return tuning_; }
  // Replaces it for programs recorded from now on: tests and benchmarks comparing variants in one
  // process (host memory already chosen stays as it is).
  void set_tuning(Tuning tuning) { tuning_ = std::move(tuning); }
  uint32_t memory_type(uint32_t type_bits, VkMemoryPropertyFlags wanted, VkMemoryPropertyFlags fallback) const;
  // The size of the heap memory type `type` is allocated from.
  uint64_t heap_bytes(uint32_t type) const { return memory_.memoryHeaps[memory_.memoryTypes[type].heapIndex].size; }
  // Device memory the buffers of this context hold now (for out-of-memory messages).
  uint64_t allocated_bytes() const { return allocated_bytes_.load(); }
  void count_allocation(int64_t bytes) const { allocated_bytes_ += uint64_t(bytes); }
  // Queue submissions made so far (each waits on its own fence): what a frame's latency pays for
  // on a GPU, counted for the tests.
  uint64_t submissions() const { return submissions_.load(); }
  // The memory types a host allocation at `pointer` can be imported as (host_pointer_import only).
  uint32_t host_pointer_memory_types(void* pointer) const;

  // Compiled pipelines are shared by everything that runs on this context.
  const Kernel& kernel(const KernelDesc& desc);

  // Number of validation-layer messages (warnings and errors) seen so far.
  uint64_t validation_messages() const { return validation_messages_.load(); }
  bool validation_enabled() const { return messenger_ != VK_NULL_HANDLE; }

  // Runs `record` in a one-shot command buffer and waits for it.
  template <class F>
  void one_shot(F&& record) {
    VkCommandBuffer cb = begin_one_shot();
    record(cb);
    end_one_shot(cb);
  }
  void submit_and_wait(const std::vector<VkCommandBuffer>& cbs) const;
  // A primary command buffer from the context's pool (the caller frees it there).
  VkCommandBuffer allocate_command_buffer() const;

  void save_pipeline_cache() const;

 private:
  void create_instance(bool validation);
  // `source` names where `wanted` came from, for messages.
  void choose_device(const std::string& wanted, const std::string& source, bool verbose);
  // info_ (what physical_ supports) and memory_; then tuning_ from info_.
  void describe_device();
  void resolve_tuning();
  void create_command_pool();
  void load_host_pointer_import();
  void create_device();
  void load_pipeline_cache(const std::string& cache_dir);
  VkCommandBuffer begin_one_shot();
  void end_one_shot(VkCommandBuffer cb);
  static VKAPI_ATTR VkBool32 VKAPI_CALL on_debug_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                         VkDebugUtilsMessageTypeFlagsEXT types,
                                                         const VkDebugUtilsMessengerCallbackDataEXT* data,
                                                         void* self);

  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  bool owns_device_ = true;  // false on an ExternalDevice
  VkQueue queue_ = VK_NULL_HANDLE;
  uint32_t queue_family_ = 0;
  VkCommandPool command_pool_ = VK_NULL_HANDLE;
  VkPipelineCache pipeline_cache_ = VK_NULL_HANDLE;
  Tuning tuning_;
  std::filesystem::path cache_file_;
  VkPhysicalDeviceMemoryProperties memory_{};
  PFN_vkGetMemoryHostPointerPropertiesEXT get_host_pointer_properties_ = nullptr;
  DeviceInfo info_;
  std::atomic<uint64_t> validation_messages_{0};
  mutable std::atomic<uint64_t> allocated_bytes_{0};
  mutable std::atomic<uint64_t> submissions_{0};
  std::map<std::string, std::unique_ptr<Kernel>> kernels_;
};

// One tuning variable set on a context for this object's lifetime (Tuning::apply), then the
// context's tuning as it was: tests and benchmarks that compare variants in one process.
class ScopedTuning {
 public:
  ScopedTuning(Context& ctx, const std::string& name, const std::string& value) : ctx_(ctx), saved_(ctx.tuning()) {
    Tuning changed = saved_;
    changed.apply(ctx.info(), name, value);
    ctx.set_tuning(std::move(changed));
  }
  ~ScopedTuning() { ctx_.set_tuning(saved_); }
  ScopedTuning(const ScopedTuning&) = delete;
  ScopedTuning& operator=(const ScopedTuning&) = delete;

 private:
  Context& ctx_;
  Tuning saved_;
};

}  // namespace dytanvo::rt
