#include "runtime/tensor.h"

#include "runtime/error.h"

namespace dytanvo::rt {

const char* element_name(Element e) { return e == Element::F16 ? "fp16" : "fp32"; }

std::string Shape::str() const {
  std::string s = "[";  // appended piecewise: GCC 12 warns (-Wrestrict) about "[" + std::string
  s += std::to_string(n) + "," + std::to_string(c) + "," + std::to_string(h) + "," + std::to_string(w) + "]";
  return s;
}

const std::string& Tensor::name() const {
  static const std::string none = "(null tensor)";
  return slot_ ? slot_->name : none;
}

Tensor Tensor::channels(int c0, int count) const {
  if (c0 < 0 || count < 0 || c0 + count > shape_.c)
    throw RuntimeError("tensor '" + name() + "' " + shape_.str() + ": channel slice [" + std::to_string(c0) + ", " +
                       std::to_string(c0 + count) + ") is out of range");
  return Tensor(slot_, offset_ + uint64_t(c0) * shape_.plane(), Shape{shape_.n, count, shape_.h, shape_.w}, batch_stride_);
}

Tensor Tensor::reshaped(Shape shape) const {
  if (!contiguous() || shape.numel() != shape_.numel())
    throw RuntimeError("tensor '" + name() + "' " + shape_.str() + " cannot be viewed as " + shape.str());
  return Tensor(slot_, offset_, shape, uint64_t(shape.c) * shape.plane());
}

void expect_shape(const std::string& what, const char* role, const Tensor& t, const Shape& want) {
  if (t.shape() != want)
    throw RuntimeError(what + ": " + role + " '" + t.name() + "' has shape " + t.shape().str() + ", expected " + want.str());
}

}  // namespace dytanvo::rt
