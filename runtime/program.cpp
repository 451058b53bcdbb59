#include "runtime/program.h"

#include <algorithm>
#include <bit>
#include <cstring>

#include <Eigen/Core>

#include "runtime/arena.h"
#include "runtime/context.h"
#include "runtime/error.h"
#include "runtime/hazard.h"
#include "runtime/host_transfer.h"
#include "runtime/timestamp_queries.h"

namespace dytanvo::rt {
namespace {

constexpr uint64_t kSlotAlignment = 64;  // bytes; keeps vec4 loads of whole slots aligned
constexpr uint32_t kMaxPushBytes = 128;  // the minimum every Vulkan device guarantees

void global_barrier(VkCommandBuffer cb, VkPipelineStageFlags src, VkAccessFlags src_access, VkPipelineStageFlags dst,
                    VkAccessFlags dst_access) {
  VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  b.srcAccessMask = src_access;
  b.dstAccessMask = dst_access;
  vkCmdPipelineBarrier(cb, src, dst, 0, 1, &b, 0, nullptr, 0, nullptr);
}

constexpr VkAccessFlags kShaderRW = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;

}  // namespace

uint32_t f32_bits(float v) { return std::bit_cast<uint32_t>(v); }

uint32_t Program::query_of_dispatch(size_t index) const {
  return static_cast<uint32_t>(index + dispatch_segment_[index] + 1);
}

Program::Program(Context& ctx, std::string name, Element storage)
    : ctx_(ctx), name_(std::move(name)), storage_(storage) {
  if (storage == Element::F16 && !ctx.info().fp16_storage)
    throw RuntimeError("program '" + name_ + "': fp16 storage needs storageBuffer16BitAccess and R16F/RGBA16F uniform "
                       "texel buffers, which device " + ctx.info().name + " does not support; use fp32");
  segments_.push_back({"main"});
}

Program::~Program() {
  VkDevice dev = ctx_.device();
  for (Segment& s : segments_)
    if (s.commands) vkFreeCommandBuffers(dev, ctx_.command_pool(), 1, &s.commands);
  for (auto& [name, upload] : uploads_) vkFreeCommandBuffers(dev, ctx_.command_pool(), 1, &upload.commands);
}

TensorSlot* Program::new_slot(Storage storage, uint64_t elements, std::string name) {
  if (finalized()) throw RuntimeError("program '" + name_ + "': tensor '" + name + "' declared after finalize()");
  TensorSlot& s = slots_.emplace_back();
  s.storage = storage;
  s.elements = elements;
  s.element = storage_;
  s.name = std::move(name);
  s.index = static_cast<uint32_t>(slots_.size() - 1);
  return &s;
}

Tensor Program::make_tensor(Storage storage, Shape shape, std::string name) {
  if (shape.n < 0 || shape.c < 0 || shape.h < 0 || shape.w < 0)
    throw RuntimeError("tensor '" + name + "': negative dimension in " + shape.str());
  TensorSlot* s = new_slot(storage, uint64_t(shape.numel()), std::move(name));
  return Tensor(s, 0, shape, uint64_t(shape.c) * shape.plane());
}

Tensor Program::make_tensor(Storage storage, const Dims& dims, std::string name) {
  if (dims.rank() < 1) throw RuntimeError("tensor '" + name + "': no dimensions");
  TensorSlot* s = new_slot(storage, uint64_t(dims.numel()), std::move(name));
  return Tensor(s, 0, dims, dense_strides(dims));
}

Tensor Program::intermediate_nd(const Dims& dims, std::string name) {
  return make_tensor(Storage::Arena, dims, std::move(name));
}
Tensor Program::persistent_nd(const Dims& dims, std::string name) {
  return make_tensor(Storage::Persistent, dims, std::move(name));
}
Tensor Program::dedicated_nd(const Dims& dims, std::string name) {
  return make_tensor(Storage::Dedicated, dims, std::move(name));
}

Tensor Program::constant_nd(const Dims& dims, std::string name, std::vector<float> data) {
  const int64_t n = dims.numel();
  Tensor flat = constant(Shape{1, 1, 1, int(n)}, std::move(name), std::move(data));
  return flat.reshaped_nd(dims);
}

Tensor Program::flat_constant(std::string name, std::vector<float> data) {
  return flat_constant(std::move(name), std::move(data), storage_);
}

Tensor Program::flat_constant(std::string name, std::vector<float> data, Element element) {
  const int n = static_cast<int>(data.size());  // read before `data` is moved from
  return constant(Shape{1, 1, 1, n}, std::move(name), std::move(data), element);
}

Tensor Program::intermediate(Shape shape, std::string name) { return make_tensor(Storage::Arena, shape, std::move(name)); }
Tensor Program::persistent(Shape shape, std::string name) { return make_tensor(Storage::Persistent, shape, std::move(name)); }
Tensor Program::dedicated(Shape shape, std::string name) { return make_tensor(Storage::Dedicated, shape, std::move(name)); }

Tensor Program::shared_scratch(Shape shape, const std::string& name) {
  for (auto& [n, slot] : shared_scratch_)
    if (n == name) {
      if (finalized()) throw RuntimeError("program '" + name_ + "': tensor '" + name + "' declared after finalize()");
      slot->elements = std::max<uint64_t>(slot->elements, uint64_t(shape.numel()));
      return Tensor(slot, 0, shape, uint64_t(shape.c) * shape.plane());
    }
  Tensor t = make_tensor(Storage::Dedicated, shape, name);
  shared_scratch_.push_back({name, t.slot()});
  return t;
}

uint64_t Program::dedicated_bytes() const {
  uint64_t n = 0;
  for (const auto& b : dedicated_) n += b->bytes();
  return n;
}

Tensor Program::constant(Shape shape, std::string name, std::vector<float> data) {
  return constant(shape, std::move(name), std::move(data), storage_);
}

Tensor Program::constant(Shape shape, std::string name, std::vector<float> data, Element element) {
  if (data.size() < uint64_t(shape.numel()))
    throw RuntimeError("constant '" + name + "' " + shape.str() + " given only " + std::to_string(data.size()) + " values");
  Tensor t = make_tensor(Storage::Constant, shape, std::move(name));
  t.slot()->elements = data.size();
  t.slot()->element = element;
  constant_data_.resize(slots_.size());
  constant_data_[t.slot()->index] = std::move(data);
  return t;
}

void Program::touch(const Tensor& t, uint32_t step) {
  TensorSlot* s = t.slot();
  s->first_step = std::min(s->first_step, step);
  s->last_step = std::max(s->last_step, step);
}

int Program::begin_segment(std::string name) {
  if (finalized()) throw RuntimeError("program '" + name_ + "': segment '" + name + "' begun after finalize()");
  segments_.back().end = dispatches_.size();
  if (segments_.back().first == dispatches_.size() && segments_.size() == 1 && segments_[0].name == "main") {
    segments_[0].name = std::move(name);  // an empty default segment is simply renamed
    return 0;
  }
  segments_.push_back({std::move(name), dispatches_.size(), dispatches_.size()});
  return segment_count() - 1;
}

int Program::segment_index(const std::string& name) const {
  for (size_t i = 0; i < segments_.size(); ++i)
    if (segments_[i].name == name) return static_cast<int>(i);
  throw RuntimeError("program '" + name_ + "' has no segment '" + name + "'");
}

void Program::add(Dispatch d) {
  if (finalized()) throw RuntimeError("program '" + name_ + "': dispatch '" + d.name + "' added after finalize()");
  ClaimPlan plan = plan_claims(ctx_.info(), ctx_.tuning(), d);
  plan.first_counter = counter_words_;
  if (d.claimable) d.constants.push_back(plan.threads);  // claimed_work.glsl's CLAIM_THREADS
  const uint32_t push_bytes = 4 * static_cast<uint32_t>(d.bindings.size() + d.push.size() + (d.claimable ? 5 : 0));
  if (push_bytes > kMaxPushBytes)
    throw RuntimeError("dispatch '" + d.name + "': " + std::to_string(push_bytes) + " bytes of push constants exceed " +
                       std::to_string(kMaxPushBytes));
  for (const Binding& b : d.bindings) {
    if (!b.tensor.valid()) throw RuntimeError("dispatch '" + d.name + "': a binding has no tensor");
    const Element declared = b.always_f32 ? Element::F32 : storage_;
    if (!b.texel && b.tensor.element() != declared)
      throw RuntimeError("dispatch '" + d.name + "': '" + b.tensor.name() + "' is " + element_name(b.tensor.element()) +
                         " but the shader reads it as " + element_name(declared));
    if (b.written && b.tensor.slot()->storage == Storage::Constant)
      throw RuntimeError("dispatch '" + d.name + "' writes constant '" + b.tensor.name() + "'");
    if (b.tensor.offset_in_slot() + b.tensor.extent() > b.tensor.slot()->elements)
      throw RuntimeError("dispatch '" + d.name + "': view of '" + b.tensor.name() + "' runs past its storage");
    touch(b.tensor, static_cast<uint32_t>(dispatches_.size()));
  }
  uint32_t texel = 0;
  for (size_t i = 0; i < d.bindings.size(); ++i)
    if (d.bindings[i].texel) {
      if (d.bindings[i].written) throw RuntimeError("dispatch '" + d.name + "': a texel-buffer binding cannot be written");
      texel |= 1u << i;
    }
  // A claiming shader's claim counters are one more storage buffer, after the tensors.
  const uint32_t descriptors = static_cast<uint32_t>(d.bindings.size()) + (d.claimable ? 1u : 0u);
  KernelDesc kd{d.shader, descriptors, texel, push_bytes, d.local_size, d.constants, storage_ == Element::F16};
  kernels_.push_back(&ctx_.kernel(kd));
  claim_plans_.push_back(plan);
  counter_words_ += plan.threads;
  dispatches_.push_back(std::move(d));
  dispatch_segment_.push_back(segment_count() - 1);
}

void Program::plan_memory() {
  const uint32_t last = dispatches_.empty() ? 0 : static_cast<uint32_t>(dispatches_.size() - 1);
  std::vector<ArenaRequest> requests;
  std::vector<TensorSlot*> planned;
  for (TensorSlot& s : slots_) {
    if (s.storage == Storage::Constant || s.storage == Storage::Dedicated) continue;
    const uint64_t bytes = s.elements * element_bytes(s.element);
    ArenaRequest r{bytes, s.first_step, s.last_step};
    if (s.storage == Storage::Persistent || s.first_step == UINT32_MAX) r = {bytes, 0, last};
    requests.push_back(r);
    planned.push_back(&s);
  }
  // The arena in blocks that one binding can reach (a texel view's elements too), each tensor
  // inside one: one buffer per block.
  const uint64_t texel_limit = ctx_.info().max_texel_buffer_elements;
  uint64_t block = ctx_.info().max_storage_buffer_range;
  if (uses_texel_bindings()) block = std::min(block, texel_limit * element_bytes(storage_));
  block = block / kSlotAlignment * kSlotAlignment;
  for (size_t i = 0; i < planned.size(); ++i)
    if (align_up(requests[i].bytes, kSlotAlignment) > block)
      throw RuntimeError("program '" + name_ + "': tensor '" + planned[i]->name + "' needs " +
                         std::to_string(requests[i].bytes) + " bytes, more than one binding of this device reaches (" +
                         std::to_string(block) + ")");
  ArenaPlan plan = plan_arena(requests, kSlotAlignment, block);
  const uint64_t blocks = std::max<uint64_t>((plan.total + block - 1) / block, 1);
  std::vector<uint64_t> block_bytes(blocks, 0);
  for (size_t i = 0; i < planned.size(); ++i) {
    TensorSlot& s = *planned[i];
    const uint64_t b = plan.offsets[i] / block, at = plan.offsets[i] % block;
    s.buffer = static_cast<uint32_t>(b);
    s.offset = at / element_bytes(s.element);
    block_bytes[b] = std::max(block_bytes[b], at + align_up(requests[i].bytes, kSlotAlignment));
  }
  arena_bytes_ = 0;
  for (uint64_t b = 0; b < blocks; ++b) {
    const uint64_t bytes = align_up(std::max<uint64_t>(block_bytes[b], 4), 4);
    arena_bytes_ += bytes;
    arenas_.push_back(std::make_unique<Buffer>(ctx_, bytes, Buffer::Kind::Device,
                                               name_ + ".arena" + (b ? std::to_string(b) : std::string())));
  }
  for (TensorSlot& s : slots_) {
    if (s.storage != Storage::Dedicated) continue;
    if (uses_texel_bindings() && s.elements > texel_limit)
      throw RuntimeError("program '" + name_ + "': dedicated tensor '" + s.name + "' exceeds maxTexelBufferElements");
    s.offset = 0;
    s.buffer = static_cast<uint32_t>(dedicated_.size());
    // Whole slots, as in the arena: an RGBA texel view then reaches the last elements too.
    const uint64_t bytes = align_up(std::max<uint64_t>(s.elements * element_bytes(s.element), 4), kSlotAlignment);
    dedicated_.push_back(std::make_unique<Buffer>(ctx_, bytes, Buffer::Kind::Device,
                                                  name_ + "." + s.name));
  }

  pack_constants();
}

// Constants go into as few buffers as the device's buffer-range limits allow, in order, each
// at a 64-byte boundary (a whole number of elements of either type).
void Program::pack_constants() {
  uint64_t limit = ctx_.info().max_storage_buffer_range;
  if (uses_texel_bindings()) limit = std::min(limit, ctx_.info().max_texel_buffer_elements * element_bytes(storage_));
  limit = limit / kSlotAlignment * kSlotAlignment;
  std::vector<uint64_t> sizes{0};  // bytes
  for (TensorSlot& s : slots_) {
    if (s.storage != Storage::Constant) continue;
    const uint64_t padded = align_up(s.elements * element_bytes(s.element), kSlotAlignment);
    if (padded > limit)
      throw RuntimeError("program '" + name_ + "': constant '" + s.name + "' has " + std::to_string(s.elements) +
                         " elements, more than one buffer of this device can hold (" + std::to_string(limit) + " bytes)");
    if (sizes.back() + padded > limit) sizes.push_back(0);
    s.buffer = static_cast<uint32_t>(sizes.size() - 1);
    s.offset = sizes.back() / element_bytes(s.element);
    sizes.back() += padded;
  }
  constant_bytes_ = 0;
  for (size_t i = 0; i < sizes.size(); ++i) {
    constant_bytes_ += sizes[i];
    constants_.push_back(std::make_unique<Buffer>(ctx_, std::max<uint64_t>(sizes[i], 4), Buffer::Kind::Device,
                                                  name_ + ".constants" + std::to_string(i)));
  }
}

void Program::upload_constants() {
  for (uint32_t i = 0; i < constants_.size(); ++i) {
    Buffer& target = *constants_[i];
    Buffer staging(ctx_, target.bytes(), Buffer::Kind::Staging, target.name() + ".staging");
    auto* dst = static_cast<char*>(staging.mapped());
    std::memset(dst, 0, target.bytes());
    for (TensorSlot& s : slots_)
      if (s.storage == Storage::Constant && s.buffer == i)
        encode(constant_data_[s.index], s.element, dst + s.offset * element_bytes(s.element));
    ctx_.one_shot([&](VkCommandBuffer cb) {
      VkBufferCopy region{0, 0, target.bytes()};
      vkCmdCopyBuffer(cb, staging.handle(), target.handle(), 1, &region);
    });
  }
  constant_data_.clear();
  constant_data_.shrink_to_fit();
}

Buffer& Program::buffer_of(const Tensor& t) const {
  switch (t.slot()->storage) {
    case Storage::Constant: return *constants_[t.slot()->buffer];
    case Storage::Dedicated: return *dedicated_[t.slot()->buffer];
    default: return *arenas_[t.slot()->buffer];
  }
}

void Program::check_segment_crossings() const {
  std::vector<int> seen(slots_.size(), -1);
  for (size_t i = 0; i < dispatches_.size(); ++i)
    for (const Binding& b : dispatches_[i].bindings) {
      const TensorSlot& s = *b.tensor.slot();
      if (s.storage != Storage::Arena) continue;
      int& first = seen[s.index];
      if (first < 0) first = dispatch_segment_[i];
      else if (first != dispatch_segment_[i])
        throw RuntimeError("program '" + name_ + "': intermediate '" + s.name + "' is used by segments '" +
                           segments_[first].name + "' and '" + segments_[dispatch_segment_[i]].name +
                           "'; make it persistent");
    }
}

bool Program::uses_texel_bindings() const {
  for (const Dispatch& d : dispatches_)
    for (const Binding& b : d.bindings)
      if (b.texel) return true;
  return false;
}

void Program::finalize(bool timestamps) {
  if (finalized()) return;
  segments_.back().end = dispatches_.size();
  check_segment_crossings();
  plan_memory();
  upload_constants();
  // One buffer for every claiming dispatch's claim counters, bound even where a dispatch runs the
  // plain grid (its shader declares the binding).
  if (std::any_of(dispatches_.begin(), dispatches_.end(), [](const Dispatch& d) { return d.claimable; }))
    counters_ = std::make_unique<Buffer>(ctx_, 4 * uint64_t(std::max(counter_words_, 1u)), Buffer::Kind::Device,
                                         name_ + ".claim_counters");
  uint32_t descriptors = 0;
  for (const Dispatch& d : dispatches_) descriptors += static_cast<uint32_t>(d.bindings.size()) + (d.claimable ? 1u : 0u);
  descriptor_pool_ = std::make_unique<DescriptorPool>(ctx_, static_cast<uint32_t>(dispatches_.size()), descriptors);
  if (timestamps && ctx_.info().timestamps)
    queries_ = std::make_unique<TimestampQueries>(ctx_, static_cast<uint32_t>(dispatches_.size() + segments_.size()));
  for (Segment& s : segments_) record_segment(s);
  finalized_ = true;
}

void Program::record_dispatch(VkCommandBuffer cb, size_t index, HazardTracker& hazards) {
  const Dispatch& d = dispatches_[index];
  const Kernel& k = *kernels_[index];
  VkDevice dev = ctx_.device();
  const VkDescriptorSet set = descriptor_pool_->allocate(k.set_layout(), d.name.c_str());

  std::vector<VkDescriptorBufferInfo> infos(d.bindings.size() + 1);
  std::vector<VkBufferView> views(d.bindings.size());
  std::vector<VkWriteDescriptorSet> writes(d.bindings.size());
  std::vector<uint32_t> push;
  std::vector<ByteRange> reads, written;
  for (size_t i = 0; i < d.bindings.size(); ++i) {
    const Tensor& t = d.bindings[i].tensor;
    Buffer& buf = buffer_of(t);
    writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    writes[i].dstSet = set;
    writes[i].dstBinding = static_cast<uint32_t>(i);
    writes[i].descriptorCount = 1;
    if (d.bindings[i].texel) {
      if (t.element_offset() % uint64_t(d.bindings[i].texel_components) != 0)
        throw RuntimeError("dispatch '" + d.name + "': binding " + std::to_string(i) + " ('" + t.name() +
                           "') starts at element " + std::to_string(t.element_offset()) + ", not on a whole " +
                           std::to_string(d.bindings[i].texel_components) + "-component texel");
      views[i] = buf.texel_view(d.bindings[i].texel_components, t.element());
      writes[i].descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
      writes[i].pTexelBufferView = &views[i];
    } else {
      infos[i] = {buf.handle(), 0, VK_WHOLE_SIZE};
      writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
      writes[i].pBufferInfo = &infos[i];
    }
    push.push_back(static_cast<uint32_t>(t.element_offset()));
    const uint64_t eb = element_bytes(t.element());
    ByteRange range{&buf, t.element_offset() * eb, (t.element_offset() + t.extent()) * eb};
    (d.bindings[i].written ? written : reads).push_back(range);
  }
  const ClaimPlan& plan = claim_plans_[index];
  if (d.claimable) {  // the claim counters after the tensors; the grid, the counters' base and the claims after the op's words
    infos.back() = {counters_->handle(), 0, VK_WHOLE_SIZE};
    VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    w.dstSet = set;
    w.dstBinding = static_cast<uint32_t>(d.bindings.size());
    w.descriptorCount = 1;
    w.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    w.pBufferInfo = &infos.back();
    writes.push_back(w);
  }
  vkUpdateDescriptorSets(dev, static_cast<uint32_t>(writes.size()), writes.data(), 0, nullptr);
  push.insert(push.end(), d.push.begin(), d.push.end());
  if (d.claimable) push.insert(push.end(), {d.groups[0], d.groups[1], d.groups[2], plan.first_counter, plan.claims});

  if (hazards.next(reads, written)) {
    global_barrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, kShaderRW, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                   kShaderRW);
    ++barriers_;
  }
  vkCmdBindPipeline(cb, VK_PIPELINE_BIND_POINT_COMPUTE, k.pipeline());
  vkCmdBindDescriptorSets(cb, VK_PIPELINE_BIND_POINT_COMPUTE, k.layout(), 0, 1, &set, 0, nullptr);
  if (!push.empty())
    vkCmdPushConstants(cb, k.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0,
                       static_cast<uint32_t>(push.size() * 4), push.data());
  if (d.groups[0] && d.groups[1] && d.groups[2]) {
    if (plan.threads) vkCmdDispatch(cb, plan.workgroups, 1, 1);  // the persistent workgroups
    else vkCmdDispatch(cb, d.groups[0], d.groups[1], d.groups[2]);
  }
  if (queries_) queries_->write(cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, query_of_dispatch(index));
}

void Program::record_segment(Segment& seg) {
  seg.commands = ctx_.allocate_command_buffer();
  VkCommandBuffer cb = seg.commands;
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  vk_check(vkBeginCommandBuffer(cb, &bi), "vkBeginCommandBuffer (" + name_ + "/" + seg.name + ")");
  // Host uploads and earlier submissions become visible to the shaders.
  global_barrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_HOST_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                 VK_ACCESS_TRANSFER_WRITE_BIT | VK_ACCESS_HOST_WRITE_BIT | VK_ACCESS_SHADER_WRITE_BIT,
                 VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, kShaderRW);
  // Query slots: segment k's start stamp is at first + k, then one per dispatch.
  const uint32_t first_query = static_cast<uint32_t>(seg.first + (&seg - segments_.data()));
  if (queries_) {
    queries_->reset(cb, first_query, static_cast<uint32_t>(seg.end - seg.first + 1));
    queries_->write(cb, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, first_query);
  }
  HazardTracker hazards;
  reset_counters(cb, seg);
  for (size_t i = seg.first; i < seg.end; ++i) record_dispatch(cb, i, hazards);
  // Results become visible to later transfers (downloads) and to the next segment.
  global_barrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                 VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                 VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT | kShaderRW);
  vk_check(vkEndCommandBuffer(cb), "vkEndCommandBuffer (" + name_ + "/" + seg.name + ")");
}

// Zeroes the segment's claim counters before its first dispatch: a replay claims every
// workgroup again. The earlier submissions' claims finish first; the claims after wait for the fill.
void Program::reset_counters(VkCommandBuffer cb, const Segment& seg) const {
  if (seg.first == seg.end) return;
  const ClaimPlan& last = claim_plans_[seg.end - 1];
  const uint32_t first = claim_plans_[seg.first].first_counter, words = last.first_counter + last.threads - first;
  if (!words) return;
  global_barrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, kShaderRW, VK_PIPELINE_STAGE_TRANSFER_BIT,
                 VK_ACCESS_TRANSFER_WRITE_BIT);
  vkCmdFillBuffer(cb, counters_->handle(), 4 * uint64_t(first), 4 * uint64_t(words), 0);
  global_barrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                 kShaderRW);
}

void Program::require_finalized(const char* what) const {
  if (!finalized()) throw RuntimeError(std::string("program '") + name_ + "': " + what + " before finalize()");
}

void Program::run() {
  require_finalized("run()");
  std::vector<VkCommandBuffer> all = take_pending_uploads();
  for (const Segment& s : segments_) all.push_back(s.commands);
  ctx_.submit_and_wait(all);
}

void Program::run(int segment) { run(std::vector<int>{segment}); }

void Program::run(const std::vector<int>& segments) {
  require_finalized("run()");
  for (int s : segments)
    if (s < 0 || s >= segment_count()) throw RuntimeError("program '" + name_ + "': no segment " + std::to_string(s));
  std::vector<VkCommandBuffer> cbs = take_pending_uploads();
  for (int s : segments) cbs.push_back(segments_[s].commands);
  ctx_.submit_and_wait(cbs);
}

std::vector<VkCommandBuffer> Program::take_pending_uploads() const {
  std::vector<VkCommandBuffer> cbs;
  for (const Upload* u : pending_uploads_) cbs.push_back(u->commands);
  pending_uploads_.clear();  // submitted next, or lost with the device: never twice
  return cbs;
}

void Program::submit_pending_uploads() const {
  if (!pending_uploads_.empty()) ctx_.submit_and_wait(take_pending_uploads());
}

const Program::Upload& Program::recorded_upload(const std::string& name, const Buffer& staging, const Tensor& t,
                                                std::vector<VkBufferCopy> regions) {
  auto same = [](const std::vector<VkBufferCopy>& a, const std::vector<VkBufferCopy>& b) {
    return std::equal(a.begin(), a.end(), b.begin(), b.end(), [](const VkBufferCopy& x, const VkBufferCopy& y) {
      return x.srcOffset == y.srcOffset && x.dstOffset == y.dstOffset && x.size == y.size;
    });
  };
  Upload& u = uploads_[name];
  if (u.commands && u.staging == staging.handle() && same(u.regions, regions)) return u;
  if (u.commands) vkFreeCommandBuffers(ctx_.device(), ctx_.command_pool(), 1, &u.commands);
  u = Upload{staging.handle(), std::move(regions), ctx_.allocate_command_buffer()};
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  vk_check(vkBeginCommandBuffer(u.commands, &bi), "vkBeginCommandBuffer");
  record_upload_copy(u.commands, staging, t, u.regions);
  vk_check(vkEndCommandBuffer(u.commands), "vkEndCommandBuffer");
  return u;
}

void Program::record_upload_copy(VkCommandBuffer cb, const Buffer& staging, const Tensor& t,
                                 const std::vector<VkBufferCopy>& regions) const {
  global_barrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, kShaderRW, VK_PIPELINE_STAGE_TRANSFER_BIT,
                 VK_ACCESS_TRANSFER_WRITE_BIT);
  vkCmdCopyBuffer(cb, staging.handle(), buffer_of(t).handle(), static_cast<uint32_t>(regions.size()), regions.data());
  // The copy before whatever follows it in the submission (the run's dispatches, or a read).
  global_barrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                 VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                 kShaderRW | VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT);
}

// Frames' inputs and outputs are well under this; larger transfers (tests and debugging reading
// whole cost volumes) take a buffer for the call rather than hold one for the program's life.
constexpr uint64_t kKeptStagingBytes = uint64_t(32) << 20;

Buffer& Program::transfer_staging(const std::string& name, uint64_t bytes, std::unique_ptr<Buffer>& temporary) const {
  if (bytes > kKeptStagingBytes) {
    temporary = std::make_unique<Buffer>(ctx_, bytes, Buffer::Kind::Staging, name);
    return *temporary;
  }
  std::unique_ptr<Buffer>& b = transfer_staging_[name];
  if (!b || b->bytes() < bytes) {
    b.reset();  // the smaller one goes first: device memory may be tight
    b = std::make_unique<Buffer>(ctx_, bytes, Buffer::Kind::Staging, name);
  }
  return *b;
}

void Program::write(const Tensor& t, std::span<const float> data) {
  require_finalized("write()");
  if (t.slot()->storage == Storage::Constant) throw RuntimeError("cannot write constant tensor '" + t.name() + "'");
  if (data.size() != uint64_t(t.dims().numel()))
    throw RuntimeError("write to '" + t.name() + "' " + t.dims().str() + ": expected " + std::to_string(t.dims().numel()) +
                       " values, got " + std::to_string(data.size()));
  if (data.empty()) return;
  const std::string name = t.name() + ".upload";
  const uint64_t bytes = data.size() * element_bytes(t.element());
  auto regions = view_regions(t, true);
  if (bytes <= kKeptStagingBytes) {
    auto it = uploads_.find(name);
    // The staging buffer still holds a pending copy's data: that copy goes first.
    if (it != uploads_.end() &&
        std::find(pending_uploads_.begin(), pending_uploads_.end(), &it->second) != pending_uploads_.end())
      submit_pending_uploads();
    std::unique_ptr<Buffer> unused;
    Buffer& staging = transfer_staging(name, bytes, unused);
    encode(data, t.element(), staging.mapped());
    pending_uploads_.push_back(&recorded_upload(name, staging, t, std::move(regions)));
    return;
  }
  submit_pending_uploads();
  std::unique_ptr<Buffer> temporary;
  Buffer& staging = transfer_staging(name, bytes, temporary);
  encode(data, t.element(), staging.mapped());
  ctx_.one_shot([&](VkCommandBuffer cb) { record_upload_copy(cb, staging, t, regions); });
}

std::vector<float> Program::read(const Tensor& t) const {
  require_finalized("read()");
  std::vector<float> out(t.dims().numel());
  if (out.empty()) return out;
  submit_pending_uploads();
  std::unique_ptr<Buffer> temporary;
  Buffer& staging = transfer_staging(t.name() + ".download", out.size() * element_bytes(t.element()), temporary);
  auto regions = view_regions(t, false);
  const Buffer& src = buffer_of(t);
  ctx_.one_shot([&](VkCommandBuffer cb) {
    vkCmdCopyBuffer(cb, src.handle(), staging.handle(), static_cast<uint32_t>(regions.size()), regions.data());
    global_barrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_HOST_BIT,
                   VK_ACCESS_HOST_READ_BIT);
  });
  decode(staging.mapped(), t.element(), out);
  return out;
}

Program::DeviceRegion Program::device_region(const Tensor& t) const {
  require_finalized("device_region()");
  if (!t.contiguous() || t.layout() != ChannelLayout::Planar)
    throw RuntimeError("device_region(" + t.name() + "): the tensor is not one dense planar block");
  submit_pending_uploads();  // the application may read the region as soon as it has it
  const uint64_t eb = element_bytes(t.element());
  return {buffer_of(t).handle(), t.element_offset() * eb, t.dims().numel() * eb};
}

void Program::fill_slot(const Tensor& t, float value) {
  require_finalized("fill_slot()");
  const TensorSlot& s = *t.slot();
  if (s.storage == Storage::Constant) throw RuntimeError("cannot fill constant tensor '" + t.name() + "'");
  submit_pending_uploads();
  ctx_.one_shot([&](VkCommandBuffer cb) {
    global_barrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, kShaderRW, VK_PIPELINE_STAGE_TRANSFER_BIT,
                   VK_ACCESS_TRANSFER_WRITE_BIT);
    const uint64_t eb = element_bytes(s.element);
    // vkCmdFillBuffer writes 32-bit words: two halves per word in fp16 (slots start on 64-byte
    // boundaries, so rounding the size up to a word stays inside the slot's padding).
    uint32_t word = std::bit_cast<uint32_t>(value);
    if (s.element == Element::F16) {
      const uint16_t half = std::bit_cast<uint16_t>(Eigen::half(value));
      word = uint32_t(half) | uint32_t(half) << 16;
    }
    vkCmdFillBuffer(cb, buffer_of(t).handle(), s.offset * eb, align_up(std::max<uint64_t>(s.elements, 1) * eb, 4), word);
  });
}

std::vector<DispatchTiming> Program::timings(int segment) const {
  std::vector<DispatchTiming> out;
  if (!queries_) return out;
  if (segment >= segment_count()) throw RuntimeError("program '" + name_ + "': no segment " + std::to_string(segment));
  // Only the asked segment's stamps: a segment that never ran has none to wait for.
  const uint32_t count = static_cast<uint32_t>(dispatches_.size() + segments_.size());
  uint32_t first = 0, last = count;  // [first, last)
  if (segment >= 0) {
    first = static_cast<uint32_t>(segments_[segment].first + segment);
    last = static_cast<uint32_t>(segments_[segment].end + segment + 1);
  }
  std::vector<uint64_t> stamps(count);
  queries_->read(first, last, stamps);
  const double ns = queries_->period_ns();
  for (size_t i = 0; i < dispatches_.size(); ++i) {
    if (segment >= 0 && dispatch_segment_[i] != segment) continue;
    const size_t q = query_of_dispatch(i);  // the previous stamp (q - 1) ends the prior dispatch or starts the segment
    out.push_back({dispatches_[i].name, double(stamps[q] - stamps[q - 1]) * ns * 1e-6, dispatches_[i].shader});
  }
  return out;
}

double Program::segment_ms(int segment) const {
  double total = 0;
  for (const auto& t : timings(segment)) total += t.ms;
  return total;
}

}  // namespace dytanvo::rt
