#include "runtime/tensor.h"

#include "runtime/error.h"

namespace dytanvo::rt {

const char* element_name(Element e) { return e == Element::F16 ? "fp16" : "fp32"; }

std::string Shape::str() const {
  std::string s = "[";  // appended piecewise: GCC 12 warns (-Wrestrict) about "[" + std::string
  s += std::to_string(n) + "," + std::to_string(c) + "," + std::to_string(h) + "," + std::to_string(w) + "]";
  return s;
}

Dims::Dims(std::initializer_list<int64_t> extents) : Dims(std::vector<int64_t>(extents)) {}

Dims::Dims(const std::vector<int64_t>& extents) : rank_(int(extents.size())) {
  if (rank_ < 1 || rank_ > kMaxRank)
    throw RuntimeError("tensor rank " + std::to_string(rank_) + " is outside 1.." + std::to_string(kMaxRank));
  for (int i = 0; i < rank_; ++i) {
    if (extents[i] < 0) throw RuntimeError("negative tensor extent " + std::to_string(extents[i]));
    extent_[i] = extents[i];
  }
}

int64_t Dims::numel() const {
  int64_t n = rank_ > 0 ? 1 : 0;
  for (int i = 0; i < rank_; ++i) n *= extent_[i];
  return n;
}

bool Dims::operator==(const Dims& o) const {
  if (rank_ != o.rank_) return false;
  for (int i = 0; i < rank_; ++i)
    if (extent_[i] != o.extent_[i]) return false;
  return true;
}

std::string Dims::str() const {
  std::string s = "[";
  for (int i = 0; i < rank_; ++i) s += (i ? "," : "") + std::to_string(extent_[i]);
  return s + "]";
}

Tensor::Strides dense_strides(const Dims& dims) {
  Tensor::Strides strides{};
  uint64_t step = 1;
  for (int i = dims.rank() - 1; i >= 0; --i) {
    strides[i] = step;
    step *= uint64_t(dims[i]);
  }
  return strides;
}

Tensor::Tensor(TensorSlot* slot, uint64_t offset, Shape shape, uint64_t batch_stride)
    : slot_(slot),
      offset_(offset),
      dims_{shape.n, shape.c, shape.h, shape.w},
      strides_{batch_stride, uint64_t(shape.plane()), uint64_t(shape.w), 1},
      shape_(shape),
      nchw_(true) {}

Tensor::Tensor(TensorSlot* slot, uint64_t offset, const Dims& dims, const Strides& strides)
    : slot_(slot), offset_(offset), dims_(dims), strides_(strides) {
  nchw_ = dims.rank() == 4 && strides[3] == 1 && strides[2] == uint64_t(dims[3]) &&
          strides[1] == uint64_t(dims[2] * dims[3]);
  if (nchw_) shape_ = Shape{int(dims[0]), int(dims[1]), int(dims[2]), int(dims[3])};
}

const Shape& Tensor::shape() const {
  if (!nchw_)
    throw RuntimeError("tensor '" + name() + "' " + dims_.str() + " (rank " + std::to_string(rank()) +
                       ") is not a rank-4 NCHW view, which this needs");
  return shape_;
}

bool Tensor::contiguous() const {
  const Strides dense = dense_strides(dims_);
  for (int i = 0; i < rank(); ++i)
    if (dims_[i] > 1 && strides_[i] != dense[i]) return false;
  return true;
}

Tensor Tensor::with_layout(ChannelLayout layout) const {
  Tensor t = *this;
  t.layout_ = layout;
  return t;
}

uint64_t Tensor::extent() const {
  if (dims_.numel() == 0) return 0;
  uint64_t last = 0;
  for (int i = 0; i < rank(); ++i) last += uint64_t(dims_[i] - 1) * strides_[i];
  return last + 1;
}

const std::string& Tensor::name() const {
  static const std::string none = "(null tensor)";
  return slot_ ? slot_->name : none;
}

Tensor Tensor::channels(int c0, int count) const {
  if (c0 < 0 || count < 0 || c0 + count > shape_.c)
    throw RuntimeError("tensor '" + name() + "' " + shape_.str() + ": channel slice [" + std::to_string(c0) + ", " +
                       std::to_string(c0 + count) + ") is out of range");
  return Tensor(slot_, offset_ + uint64_t(c0) * shape_.plane(), Shape{shape_.n, count, shape_.h, shape_.w}, strides_[0])
      .with_layout(layout_);
}

Tensor Tensor::slice(int axis, int64_t begin, int64_t count) const {
  if (axis < 0 || axis >= rank() || begin < 0 || count < 0 || begin + count > dims_[axis])
    throw RuntimeError("tensor '" + name() + "' " + dims_.str() + ": slice [" + std::to_string(begin) + ", " +
                       std::to_string(begin + count) + ") of axis " + std::to_string(axis) + " is out of range");
  Dims d = dims_;
  d[axis] = count;
  return Tensor(slot_, offset_ + uint64_t(begin) * strides_[axis], d, strides_).with_layout(layout_);
}

Tensor Tensor::reshaped(Shape shape) const {
  if (!contiguous() || shape.numel() != dims_.numel())
    throw RuntimeError("tensor '" + name() + "' " + dims_.str() + " cannot be viewed as " + shape.str());
  return Tensor(slot_, offset_, shape, uint64_t(shape.c) * shape.plane());
}

Tensor Tensor::reshaped_nd(const Dims& dims) const {
  if (!contiguous() || dims.numel() != dims_.numel())
    throw RuntimeError("tensor '" + name() + "' " + dims_.str() + " cannot be viewed as " + dims.str());
  return Tensor(slot_, offset_, dims, dense_strides(dims));
}

void expect_rank(const std::string& what, const char* role, const Tensor& t, int rank) {
  if (t.rank() != rank)
    throw RuntimeError(what + ": " + role + " '" + t.name() + "' is rank " + std::to_string(t.rank()) + " " +
                       t.dims().str() + ", expected rank " + std::to_string(rank));
}

void expect_shape(const std::string& what, const char* role, const Tensor& t, const Shape& want) {
  if (!t.is_nchw())
    throw RuntimeError(what + ": " + role + " '" + t.name() + "' is " + t.dims().str() + ", expected " + want.str());
  if (t.shape() != want)
    throw RuntimeError(what + ": " + role + " '" + t.name() + "' has shape " + t.shape().str() + ", expected " + want.str());
}

void expect_dims(const std::string& what, const char* role, const Tensor& t, const Dims& want) {
  if (!(t.dims() == want))
    throw RuntimeError(what + ": " + role + " '" + t.name() + "' is " + t.dims().str() + ", expected " + want.str());
}

}  // namespace dytanvo::rt
