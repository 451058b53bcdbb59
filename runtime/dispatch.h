// What an op records: one compute dispatch with its shader variant, bindings, specialization and
// push constants, and grid. Program::add takes it; the program plans everything else.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/tensor.h"

namespace dytanvo::rt {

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
  // The shader includes shaders/claimed_work.glsl: on CPU drivers its workgroups can then be claimed
  // at run time by a few persistent workgroups per driver thread instead of split among the
  // threads in fixed shares (see Program::claim_plan), so that a thread slowed by other work on
  // its core is helped by the others. The program appends what that takes (a counter binding
  // after the others, five push words after the op's, one specialization constant after the op's).
  bool claimable = false;
  // With `claimable`: at most how many loop iterations (every loop's, each pass counted) one
  // workgroup runs. lavapipe ends an invocation's loops after 65535 iterations in all, so a
  // persistent workgroup claims at most as many workgroups as fit.
  uint32_t loop_iterations = 0;
  // With `claimable`: each subgroup claims on its own, a subgroup's share of a workgroup at a time
  // (CLAIMED_SUBGROUPS: workgroups a whole number of subgroups wide in x, no barriers);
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

}  // namespace dytanvo::rt
