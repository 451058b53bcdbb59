// Shader variants that more than one op picks from the device and the program's precision.
#pragma once

#include <string>

#include "runtime/context.h"
#include "runtime/ops/conv2d.h"
#include "runtime/program.h"

namespace dytanvo::rt::ops {

// `shader`'s _wide variant (shaders/storage.glsl: pairs of floats stored as one 64-bit word) where
// it pays: on CPU drivers, where lavapipe runs each store at per-lane addresses as a loop over the
// lanes with a bounds check per scalar written, so that halving the scalars cut a Winograd input
// transform's time by 13-32 %; fp32 programs on devices with shaderInt64 only, and subgroup
// ballot (the Winograd transforms' _wide variants claim their work, shaders/claimed_work.glsl).
// Tuning::wide_stores (DYTANVO_WIDE_STORES=0 keeps the plain variants, for comparison);
// wide_stores() itself is public (conv2d.h): the planner's handovers depend on it.
inline std::string with_wide_stores(const Program& program, std::string shader) {
  return wide_stores(program) ? shader + "_wide" : shader;
}

}  // namespace dytanvo::rt::ops
