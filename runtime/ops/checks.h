// Shape checks shared by the ops: each failure names the op, the tensor and what was expected.
#pragma once

#include <string>

#include "runtime/error.h"
#include "runtime/tensor.h"

namespace dytanvo::rt::ops {

inline void expect_shape(const std::string& op, const char* role, const Tensor& t, const Shape& want) {
  if (t.shape() != want)
    throw RuntimeError(op + ": " + role + " '" + t.name() + "' has shape " + t.shape().str() + ", expected " + want.str());
}

inline void expect_channels(const std::string& op, const char* role, const Tensor& t, int c) {
  if (t.c() != c)
    throw RuntimeError(op + ": " + role + " '" + t.name() + "' " + t.shape().str() + " has " + std::to_string(t.c()) +
                       " channels, expected " + std::to_string(c));
}

inline void expect_size(const std::string& what, size_t got, size_t want) {
  if (got != want)
    throw RuntimeError(what + ": " + std::to_string(got) + " values, expected " + std::to_string(want));
}

}  // namespace dytanvo::rt::ops
