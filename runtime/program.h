// A static-shape compute program: tensors and dispatches are declared once, then finalize()
// plans the arena from the tensors' lifetimes, uploads constants, and records one command
// buffer with barriers only where a hazard exists. run() replays it.
//
// Push-constant convention shared by every shader: the block starts with one uint per
// binding, the element offset of that binding's tensor in its buffer, followed by the op's
// own words.
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <deque>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "runtime/buffer.h"
#include "runtime/kernel.h"
#include "runtime/tensor.h"

namespace dytanvo::rt {

class Context;

struct Binding {
  Tensor tensor;
  bool written = false;
};

struct Dispatch {
  std::string name;
  std::string shader;
  std::array<uint32_t, 3> local_size{64, 1, 1};
  std::vector<uint32_t> constants;  // specialization constants 3, 4, ...
  std::vector<Binding> bindings;    // binding i = bindings[i]
  std::vector<uint32_t> push;       // op words after the binding offsets
  std::array<uint32_t, 3> groups{1, 1, 1};
};

// Push-constant helper: floats travel as their bits.
uint32_t f32_bits(float v);

struct DispatchTiming {
  std::string name;
  double ms = 0;
};

class Program {
 public:
  Program(Context& ctx, std::string name);
  ~Program();
  Program(const Program&) = delete;
  Program& operator=(const Program&) = delete;

  Context& context() const { return ctx_; }

  // An intermediate: shares arena bytes with tensors whose lifetimes do not overlap.
  Tensor intermediate(Shape shape, std::string name);
  // Lives for the whole program: inputs, outputs and state kept across runs.
  Tensor persistent(Shape shape, std::string name);
  // Read-only data uploaded once at finalize(); `data` may be longer than the shape (padding).
  Tensor constant(Shape shape, std::string name, std::vector<float> data);

  void add(Dispatch d);
  void finalize(bool timestamps = false);
  bool finalized() const { return command_buffer_ != VK_NULL_HANDLE; }
  void run();

  // Host transfers of persistent (or, between runs, any) tensors; views may be strided.
  void write(const Tensor& t, std::span<const float> data);
  std::vector<float> read(const Tensor& t) const;
  // Fills a whole slot with one value (used by tests to plant sentinels).
  void fill_slot(const Tensor& t, float value);

  // Per-dispatch device times of the last run() (needs finalize(true) and device support).
  std::vector<DispatchTiming> timings() const;

  uint64_t arena_bytes() const { return arena_bytes_; }
  uint64_t constant_bytes() const { return constant_elements_ * 4; }
  size_t dispatch_count() const { return dispatches_.size(); }
  size_t barrier_count() const { return barriers_; }
  const std::vector<Dispatch>& dispatches() const { return dispatches_; }

 private:
  struct Recorded;
  TensorSlot* new_slot(Storage storage, uint64_t elements, std::string name);
  Tensor make_tensor(Storage storage, Shape shape, std::string name);
  void touch(const Tensor& t, uint32_t step);
  const Buffer& buffer_of(const Tensor& t) const;
  void plan_memory();
  void upload_constants();
  void record();
  void record_dispatch(size_t index, class HazardTracker& hazards);
  void require_finalized(const char* what) const;

  Context& ctx_;
  std::string name_;
  std::deque<TensorSlot> slots_;  // stable addresses
  std::vector<std::vector<float>> constant_data_;
  std::vector<Dispatch> dispatches_;
  std::vector<const Kernel*> kernels_;
  std::unique_ptr<Buffer> arena_, constants_;
  uint64_t arena_bytes_ = 0, constant_elements_ = 0;
  VkDescriptorPool descriptor_pool_ = VK_NULL_HANDLE;
  VkCommandBuffer command_buffer_ = VK_NULL_HANDLE;
  VkQueryPool query_pool_ = VK_NULL_HANDLE;
  size_t barriers_ = 0;
};

}  // namespace dytanvo::rt
