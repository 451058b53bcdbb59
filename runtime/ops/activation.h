#pragma once

namespace dytanvo::rt::ops {

// Fused into the producing kernel's epilogue.
enum class Activation { None = 0, ReLU = 1, LeakyReLU = 2 };

struct Epilogue {
  Activation act = Activation::None;
  float slope = 0.1f;  // LeakyReLU negative slope
};

}  // namespace dytanvo::rt::ops
