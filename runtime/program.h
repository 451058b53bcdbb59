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
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "runtime/buffer.h"
#include "runtime/dispatch.h"
#include "runtime/error.h"
#include "runtime/kernel.h"
#include "runtime/tensor.h"
#include "runtime/work_claims.h"

namespace dytanvo::rt {

class Context;
class DescriptorPool;
class TimestampQueries;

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
  // A dedicated buffer shared by every request under `name`, as large as the largest: scratch
  // whose contents matter only within one sequence of dispatches (each network's Winograd
  // transforms), so that the networks of one program do not each keep their own.
  Tensor shared_scratch(Shape shape, const std::string& name);
  // The same three of any rank (1-6), dense row-major (named apart: a braced list would fit both).
  Tensor intermediate_nd(const Dims& dims, std::string name);
  Tensor persistent_nd(const Dims& dims, std::string name);
  Tensor dedicated_nd(const Dims& dims, std::string name);
  // Read-only data uploaded once at finalize(); `data` may be longer than the shape (padding).
  // Stored in the program's precision, or as `element` when given.
  Tensor constant(Shape shape, std::string name, std::vector<float> data);
  Tensor constant(Shape shape, std::string name, std::vector<float> data, Element element);
  Tensor constant_nd(const Dims& dims, std::string name, std::vector<float> data);
  // All of `data` as one row [1, 1, 1, data.size()]: packed weights, lookup tables.
  Tensor flat_constant(std::string name, std::vector<float> data);
  Tensor flat_constant(std::string name, std::vector<float> data, Element element);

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
  // write() copies `data` into the tensor's staging buffer at once; the device copy goes in
  // front of the next run's command buffers, in the same submission (so a frame's input costs no
  // submission and fence wait of its own). read(), fill_slot(), device_region() and a transfer
  // too large to keep its staging buffer submit the pending copies first, so every call sees the
  // writes before it; an error of the device in such a copy surfaces there or in run().
  void write(const Tensor& t, std::span<const float> data);
  std::vector<float> read(const Tensor& t) const;
  // Where a contiguous tensor lives on the device, for an application reading it without a copy
  // (valid while the program lives; the arena's other tensors share its buffer).
  struct DeviceRegion {
    VkBuffer buffer = VK_NULL_HANDLE;
    uint64_t offset = 0, bytes = 0;  // in bytes
  };
  DeviceRegion device_region(const Tensor& t) const;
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
  // The staging buffer of a transfer: the kept one, or for a larger one a new `temporary`.
  Buffer& transfer_staging(const std::string& name, uint64_t bytes, std::unique_ptr<Buffer>& temporary) const;
  TensorSlot* new_slot(Storage storage, uint64_t elements, std::string name);
  Tensor make_tensor(Storage storage, Shape shape, std::string name);
  Tensor make_tensor(Storage storage, const Dims& dims, std::string name);
  void touch(const Tensor& t, uint32_t step);
  Buffer& buffer_of(const Tensor& t) const;
  bool uses_texel_bindings() const;
  void pack_constants();
  void plan_memory();
  void upload_constants();
  void check_segment_crossings() const;
  uint32_t query_of_dispatch(size_t index) const;
  void record_dispatch(VkCommandBuffer cb, size_t index, class HazardTracker& hazards);
  void require_finalized(const char* what) const;

  Context& ctx_;
  std::string name_;
  Element storage_;
  std::deque<TensorSlot> slots_;  // stable addresses
  std::vector<std::pair<std::string, TensorSlot*>> shared_scratch_;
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
  // Per dispatch: how its workgroups are claimed (shaders/claimed_work.glsl).
  std::vector<ClaimPlan> claim_plans_;
  uint32_t counter_words_ = 0;
  std::unique_ptr<Buffer> counters_;
  bool finalized_ = false;
  std::vector<std::unique_ptr<Buffer>> arenas_;  // indexed by TensorSlot::buffer: blocks of the binding range
  std::vector<std::unique_ptr<Buffer>> constants_;  // indexed by TensorSlot::buffer
  std::vector<std::unique_ptr<Buffer>> dedicated_;  // indexed by TensorSlot::buffer
  // Host-visible buffers of write() and read(), one per tensor and direction, kept so that a
  // frame's transfers allocate nothing (those up to 32 MiB).
  mutable std::map<std::string, std::unique_ptr<Buffer>> transfer_staging_;
  // write()'s device copies, recorded once per tensor name (again if its staging buffer or
  // regions change), and those written since the last submission, in write order.
  struct Upload {
    VkBuffer staging = VK_NULL_HANDLE;
    std::vector<VkBufferCopy> regions;
    VkCommandBuffer commands = VK_NULL_HANDLE;
  };
  std::map<std::string, Upload> uploads_;
  mutable std::vector<const Upload*> pending_uploads_;
  const Upload& recorded_upload(const std::string& name, const Buffer& staging, const Tensor& t,
                                std::vector<VkBufferCopy> regions);
  // Staging -> tensor, between barriers: the shaders' earlier accesses before it, it before what
  // follows (dispatches or transfers).
  void record_upload_copy(VkCommandBuffer cb, const Buffer& staging, const Tensor& t,
                          const std::vector<VkBufferCopy>& regions) const;
  // The pending uploads' command buffers, cleared from the list (they are submitted next).
  std::vector<VkCommandBuffer> take_pending_uploads() const;
  void submit_pending_uploads() const;
  uint64_t arena_bytes_ = 0, constant_bytes_ = 0;
  std::unique_ptr<DescriptorPool> descriptor_pool_;
  std::unique_ptr<TimestampQueries> queries_;
  size_t barriers_ = 0;
};

}  // namespace dytanvo::rt
