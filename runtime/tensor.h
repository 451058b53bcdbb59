// NCHW tensors of fp32 or fp16 elements (arithmetic is fp32 either way). A Tensor is a view: a storage slot (arena, constant or persistent),
// an element offset into it, a shape and a batch stride. A channel slice is a view too, so a
// concatenation is producers writing into slices of one tensor.
#pragma once

#include <cstdint>
#include <string>

namespace dytanvo::rt {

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
  Tensor() = default;
  Tensor(TensorSlot* slot, uint64_t offset, Shape shape, uint64_t batch_stride)
      : slot_(slot), offset_(offset), shape_(shape), batch_stride_(batch_stride) {}

  const Shape& shape() const { return shape_; }
  int n() const { return shape_.n; }
  int c() const { return shape_.c; }
  int h() const { return shape_.h; }
  int w() const { return shape_.w; }
  uint64_t batch_stride() const { return batch_stride_; }
  TensorSlot* slot() const { return slot_; }
  Element element() const { return slot_->element; }
  const std::string& name() const;
  bool valid() const { return slot_ != nullptr; }
  // True when the elements are one dense block (every tensor with n == 1 is).
  bool contiguous() const { return shape_.n == 1 || batch_stride_ == uint64_t(shape_.c) * shape_.plane(); }

  // Element offset in its buffer; valid after Program::finalize.
  uint64_t element_offset() const { return slot_->offset + offset_; }
  uint64_t offset_in_slot() const { return offset_; }
  // Elements from the first to one past the last that the view covers.
  uint64_t extent() const {
    return shape_.numel() == 0 ? 0 : uint64_t(shape_.n - 1) * batch_stride_ + uint64_t(shape_.c) * shape_.plane();
  }

  // Channels [c0, c0 + count) of every batch item.
  Tensor channels(int c0, int count) const;
  // The same elements read with another shape (contiguous views only).
  Tensor reshaped(Shape shape) const;

 private:
  TensorSlot* slot_ = nullptr;
  uint64_t offset_ = 0;
  Shape shape_;
  uint64_t batch_stride_ = 0;
};

// Throws RuntimeError "<what>: <role> '<name>' has shape [..], expected [..]" unless `t` has `want`.
void expect_shape(const std::string& what, const char* role, const Tensor& t, const Shape& want);

}  // namespace dytanvo::rt
