// A static-shape compute program: tensors and dispatches are declared once, then finalize()
// plans the arena from the tensors' lifetimes, uploads constants, and records the command
// buffers with barriers only where a hazard exists. run() replays them.
//
// A program is split into segments (e.g. "first frame's pyramid", "frame pair", "pose pass
// 2"), each recorded into its own command buffer and run on its own, so a stage can be run,
// repeated or timed separately. Data crossing segments lives in persistent tensors; an
// intermediate used by two segments is an error caught at finalize().
//
// Storage precision: a program stores all its tensors as fp32 (the default) or as fp16 (halves
// the memory and bandwidth; for GPUs with fast half loads), except constants made with
// Element::F32. Shaders compute in fp32 either way; in an fp16 program every dispatch runs the
// shader's fp16-storage variant. Host transfers convert, so callers always see floats.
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
#include "runtime/error.h"
#include "runtime/kernel.h"
#include "runtime/tensor.h"

namespace dytanvo::rt {

class Context;

struct Binding {
  Tensor tensor;
  bool written = false;
  bool texel = false;  // read through a uniform texel buffer (see KernelDesc::texel_bindings)
  int texel_components = 1;  // 4: an RGBA view, one texel per 4 elements (offset in texels must be whole)
  // Declared `float` in both shader variants (not store_t), so the tensor must be fp32 even in
  // an fp16 program (resize's index table).
  bool always_f32 = false;
};

struct Dispatch {
  std::string name;
  std::string shader;
  std::array<uint32_t, 3> local_size{64, 1, 1};
  std::vector<uint32_t> constants;  // specialization constants 3, 4, ...
  std::vector<Binding> bindings;    // binding i = bindings[i]
  std::vector<uint32_t> push;       // op words after the binding offsets
  std::array<uint32_t, 3> groups{1, 1, 1};
  // The shader includes shaders/balanced.glsl: on CPU drivers its workgroups can then be claimed
  // at run time by a few persistent workgroups per driver thread instead of split among the
  // threads in fixed shares (see Program::claim_plan), so that a thread slowed by other work on
  // its core is helped by the others. The program appends what that takes (a counter binding
  // after the others, five push words after the op's, one specialization constant after the op's).
  bool balanced = false;
  // With `balanced`: at most how many loop iterations (every loop's, each pass counted) one
  // workgroup runs. lavapipe ends an invocation's loops after 65535 iterations in all, so a
  // persistent workgroup claims at most as many workgroups as fit.
  uint32_t loop_iterations = 0;
  // With `balanced`: each subgroup claims on its own, a subgroup's share of a workgroup at a time
  // (BALANCED_SUBGROUPS: workgroups a whole number of subgroups wide in x, no barriers);
  // else the workgroups are one subgroup and claimed whole.
  bool claim_subgroups = false;
};

// Push-constant helper: floats travel as their bits.
uint32_t f32_bits(float v);

struct DispatchTiming {
  std::string name;
  double ms = 0;
  std::string shader;  // the kernel variant it ran (Dispatch::shader)
};

class Program {
 public:
  Program(Context& ctx, std::string name, Element storage = Element::F32);
  ~Program();
  Program(const Program&) = delete;
  Program& operator=(const Program&) = delete;

  Context& context() const { return ctx_; }
  Element storage() const { return storage_; }

  // An intermediate: shares arena bytes with tensors whose lifetimes do not overlap.
  Tensor intermediate(Shape shape, std::string name);
  // Lives for the whole program: inputs, outputs and state kept across runs.
  Tensor persistent(Shape shape, std::string name);
  // A buffer of its own, alive for the whole program (big scratch shared by many dispatches).
  Tensor dedicated(Shape shape, std::string name);
  // Read-only data uploaded once at finalize(); `data` may be longer than the shape (padding).
  // Stored in the program's precision, or as `element` when given.
  Tensor constant(Shape shape, std::string name, std::vector<float> data);
  Tensor constant(Shape shape, std::string name, std::vector<float> data, Element element);

  // Later dispatches go to a new segment; returns its index. Segment 0 ("main") always exists.
  int begin_segment(std::string name);
  int segment_count() const { return static_cast<int>(segments_.size()); }
  int segment_index(const std::string& name) const;  // throws if unknown
  const std::string& segment_name(int segment) const { return segments_.at(segment).name; }

  void add(Dispatch d);
  void finalize(bool timestamps = false);
  bool finalized() const { return finalized_; }
  void run();                 // every segment, in order, in one submission
  void run(int segment);      // one segment
  void run(const std::vector<int>& segments);  // these segments, in this order, in one submission

  // Host transfers of persistent (or, between runs, any) tensors; views may be strided.
  void write(const Tensor& t, std::span<const float> data);
  std::vector<float> read(const Tensor& t) const;
  // Fills a whole slot with one value (used by tests to plant sentinels).
  void fill_slot(const Tensor& t, float value);

  // Per-dispatch device times of the last run of each segment (needs finalize(true) and
  // device support); `segment` -1 means all segments, which must all have run.
  std::vector<DispatchTiming> timings(int segment = -1) const;
  double segment_ms(int segment) const;  // sum of its dispatch times

  uint64_t arena_bytes() const { return arena_bytes_; }
  uint64_t dedicated_bytes() const;
  uint64_t constant_bytes() const { return constant_bytes_; }
  size_t dispatch_count() const { return dispatches_.size(); }
  size_t barrier_count() const { return barriers_; }
  const std::vector<Dispatch>& dispatches() const { return dispatches_; }
  // The persistent workgroups that claim dispatch `index`'s workgroups (0: the plain grid).
  uint32_t claiming_workgroups(size_t index) const { return claim_plans_.at(index).workgroups; }

 private:
  struct Recorded;
  TensorSlot* new_slot(Storage storage, uint64_t elements, std::string name);
  Tensor make_tensor(Storage storage, Shape shape, std::string name);
  void touch(const Tensor& t, uint32_t step);
  Buffer& buffer_of(const Tensor& t) const;
  bool uses_texel_bindings() const;
  void pack_constants();
  void plan_memory();
  void upload_constants();
  void check_segment_crossings() const;
  uint32_t query_of_dispatch(size_t index) const;
  struct ClaimPlan {
    uint32_t threads = 0;     // the ranges of the grid, one per driver thread (0: the plain grid)
    uint32_t workgroups = 0;  // persistent workgroups dispatched, a whole number per thread
    uint32_t claims = 0;      // units (workgroups or subgroups' shares) each claimer may claim
    uint32_t first_counter = 0;  // its counters' first word in counters_ (one per thread)
  };
  ClaimPlan claim_plan(const Dispatch& d) const;
  void record_dispatch(VkCommandBuffer cb, size_t index, class HazardTracker& hazards);
  void require_finalized(const char* what) const;

  Context& ctx_;
  std::string name_;
  Element storage_;
  std::deque<TensorSlot> slots_;  // stable addresses
  std::vector<std::vector<float>> constant_data_;
  struct Segment {
    std::string name;
    size_t first = 0, end = 0;  // dispatch range
    VkCommandBuffer commands = VK_NULL_HANDLE;
  };
  void record_segment(Segment& segment);
  void reset_counters(VkCommandBuffer cb, const Segment& segment) const;
  std::vector<Segment> segments_;
  std::vector<Dispatch> dispatches_;
  std::vector<int> dispatch_segment_;
  std::vector<const Kernel*> kernels_;
  // Per dispatch: how its workgroups are claimed (shaders/balanced.glsl).
  std::vector<ClaimPlan> claim_plans_;
  uint32_t counter_words_ = 0;
  std::unique_ptr<Buffer> counters_;
  bool finalized_ = false;
  std::unique_ptr<Buffer> arena_;
  std::vector<std::unique_ptr<Buffer>> constants_;  // indexed by TensorSlot::buffer
  std::vector<std::unique_ptr<Buffer>> dedicated_;  // indexed by TensorSlot::buffer
  uint64_t arena_bytes_ = 0, constant_bytes_ = 0;
  VkDescriptorPool descriptor_pool_ = VK_NULL_HANDLE;
  VkQueryPool query_pool_ = VK_NULL_HANDLE;
  size_t barriers_ = 0;
};

}  // namespace dytanvo::rt
