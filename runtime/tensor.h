// Tensors of rank 1 to 6 of fp32 or fp16 elements (arithmetic is fp32 either way). A Tensor is a
// view: a storage slot (arena, constant, persistent or dedicated), an element offset into it, its
// extents and strides, and the order of its channels (ChannelLayout). A slice is a view too, so a
// concatenation is producers writing into slices of one tensor. Most ops take rank-4 NCHW views
// (shape(), channels()); those that take other ranks (cost volumes, 3-D weights) use dims().
#pragma once

#include <array>
#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

#include "runtime/ops/layout.h"

namespace dytanvo::rt {

using ops::ChannelLayout;

constexpr int kMaxRank = 6;

// The extents of a tensor of rank 1 to kMaxRank, outermost first.
class Dims {
 public:
  Dims() = default;
  // Throws RuntimeError for a rank outside 1..kMaxRank or a negative extent.
  Dims(std::initializer_list<int64_t> extents);
  explicit Dims(const std::vector<int64_t>& extents);
  int rank() const { return rank_; }
  int64_t operator[](int axis) const { return extent_[axis]; }
  int64_t& operator[](int axis) { return extent_[axis]; }
  int64_t numel() const;
  bool operator==(const Dims& o) const;
  std::string str() const;  // "[2,3,9,9,4,5]"

 private:
  int rank_ = 0;
  std::array<int64_t, kMaxRank> extent_{};
};

struct Shape {
  int n = 1, c = 1, h = 1, w = 1;
  int64_t numel() const { return int64_t(n) * c * h * w; }
  int64_t plane() const { return int64_t(h) * w; }
  bool operator==(const Shape&) const = default;
  std::string str() const;
};

// Arena: shares the program's arena by lifetime; Persistent: in the arena for the whole program;
// Constant: uploaded once; Dedicated: a buffer of its own for the whole program (large scratch
// that would push the one arena past the device's storage-buffer range).
enum class Storage { Arena, Persistent, Constant, Dedicated };

// How a tensor's elements are stored: IEEE single or half precision. A program stores its
// tensors in one of the two (its storage precision); a few constants that hold exact indices
// stay fp32 in every program.
enum class Element : uint8_t { F32, F16 };
constexpr uint32_t element_bytes(Element e) { return e == Element::F16 ? 2 : 4; }
const char* element_name(Element e);

// Owned by a Program; offsets are known once the program is finalized.
struct TensorSlot {
  Storage storage = Storage::Arena;
  uint64_t elements = 0;
  Element element = Element::F32;
  std::string name;
  uint32_t first_step = UINT32_MAX, last_step = 0;
  uint64_t offset = 0;  // elements (of its own type) from the start of its buffer, after planning
  uint32_t index = 0;   // position among the program's slots
  uint32_t buffer = 0;  // Dedicated and Constant slots: which of the program's buffers of that kind
};

class Tensor {
 public:
  using Strides = std::array<uint64_t, kMaxRank>;

  Tensor() = default;
  // A rank-4 NCHW view whose channels, rows and columns are dense, batch items `batch_stride` apart.
  Tensor(TensorSlot* slot, uint64_t offset, Shape shape, uint64_t batch_stride);
  // Any view: `strides[i]` elements between neighbours along axis i.
  Tensor(TensorSlot* slot, uint64_t offset, const Dims& dims, const Strides& strides);

  int rank() const { return dims_.rank(); }
  const Dims& dims() const { return dims_; }
  uint64_t stride(int axis) const { return strides_[axis]; }
  // True for rank-4 views with dense channels, rows and columns: what shape() and the NCHW
  // accessors describe.
  bool is_nchw() const { return nchw_; }
  // The NCHW shape; throws RuntimeError naming the tensor unless is_nchw().
  const Shape& shape() const;
  int n() const { return shape().n; }
  int c() const { return shape().c; }
  int h() const { return shape().h; }
  int w() const { return shape().w; }
  uint64_t batch_stride() const {
    (void)shape();  // NCHW views only
    return strides_[0];
  }
  TensorSlot* slot() const { return slot_; }
  Element element() const { return slot_->element; }
  const std::string& name() const;
  bool valid() const { return slot_ != nullptr; }
  // True when the elements are one dense block in row-major order.
  bool contiguous() const;
  // How channel-quad producers and consumers order the elements (Planar: as the strides say).
  ChannelLayout layout() const { return layout_; }
  Tensor with_layout(ChannelLayout layout) const;

  // Element offset in its buffer; valid after Program::finalize.
  uint64_t element_offset() const { return slot_->offset + offset_; }
  uint64_t offset_in_slot() const { return offset_; }
  // Elements from the first to one past the last that the view covers.
  uint64_t extent() const;

  // Channels [c0, c0 + count) of every batch item (NCHW views).
  Tensor channels(int c0, int count) const;
  // Indices [begin, begin + count) along `axis`, any rank.
  Tensor slice(int axis, int64_t begin, int64_t count) const;
  // The same elements read with another shape (contiguous views only).
  Tensor reshaped(Shape shape) const;
  Tensor reshaped_nd(const Dims& dims) const;  // (named apart: a braced list would fit both)

 private:
  TensorSlot* slot_ = nullptr;
  uint64_t offset_ = 0;
  Dims dims_;
  Strides strides_{};
  Shape shape_;        // dims_ as NCHW where nchw_
  bool nchw_ = false;
  ChannelLayout layout_ = ChannelLayout::Planar;
};

// Row-major strides of `dims` (the last axis dense).
Tensor::Strides dense_strides(const Dims& dims);
// Throws RuntimeError "<what>: <role> '<name>' is rank R [..], expected rank `rank`".
void expect_rank(const std::string& what, const char* role, const Tensor& t, int rank);

// Throws RuntimeError "<what>: <role> '<name>' has shape [..], expected [..]" unless `t` has `want`.
void expect_shape(const std::string& what, const char* role, const Tensor& t, const Shape& want);
// The same for any rank: `t` must have exactly the extents `want`.
void expect_dims(const std::string& what, const char* role, const Tensor& t, const Dims& want);

}  // namespace dytanvo::rt
