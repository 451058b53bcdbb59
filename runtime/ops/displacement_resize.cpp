#include "runtime/ops/displacement_resize.h"

#include "runtime/error.h"
#include "runtime/ops/checks.h"
#include "runtime/ops/resize.h"

namespace dytanvo::rt::ops {
namespace {

constexpr uint32_t kLocalSize = 64;

}  // namespace

void displacement_resize(Program& program, const std::string& name, const Tensor& x, const Tensor& out,
                         const Tensor* add) {
  expect_cost_volume(name, "input", x);
  expect_cost_volume(name, "output", out);
  const Dims& in = x.dims();
  const Dims& od = out.dims();
  for (int axis : {0, 3, 4, 5})
    if (od[axis] != in[axis])
      throw RuntimeError(name + ": output '" + out.name() + "' " + od.str() + " must match input '" + x.name() + "' " +
                         in.str() + " outside the displacement axes");
  if (add) {
    expect_cost_volume(name, "addend", *add);
    expect_dims(name, "addend", *add, od);
  }
  const uint64_t block = uint64_t(in[3]) * in[4] * in[5];
  if (block == 0 || in[1] == 0 || in[2] == 0 || od[1] == 0 || od[2] == 0)
    throw RuntimeError(name + ": input '" + x.name() + "' or output '" + out.name() + "' is empty");
  if (x.extent() >= (uint64_t(1) << 32) || out.extent() >= (uint64_t(1) << 32))
    throw RuntimeError(name + ": cost volume '" + x.name() + "' is too large");

  auto aligned = [](const Tensor& t) { return t.offset_in_slot() % 4 == 0; };
  const bool quads = block % 4 == 0 && aligned(x) && aligned(out) && (!add || aligned(*add));
  Dispatch d;
  d.name = name;
  d.shader = "displacement_resize";
  d.local_size = {kLocalSize, 1, 1};
  d.constants = {add ? 1u : 0u, quads ? 1u : 0u};
  std::vector<float> table;
  resize_axis_table(table, ResizeMode::Bilinear, false, int(in[1]), int(od[1]));
  resize_axis_table(table, ResizeMode::Bilinear, false, int(in[2]), int(od[2]));
  const Tensor t = program.flat_constant(name + ".table", std::move(table), Element::F32);
  const Tensor& addend = add ? *add : x;
  d.bindings = {{out, true}, {x, false, true, quads ? 4 : 1}, {addend, false, true, quads ? 4 : 1},
                {.tensor = t, .always_f32 = true}};
  d.push = {uint32_t(in[2]), uint32_t(od[1]), uint32_t(od[2]), uint32_t(block), uint32_t(out.stride(0)),
            uint32_t(x.stride(0)), uint32_t(add ? add->stride(0) : 0)};
  const uint64_t invocations = (block + 3) / 4;
  // Displacements in x, the fastest (see displacement_resize.comp).
  d.groups = {uint32_t(od[1] * od[2]),
              grid_groups(invocations, kLocalSize, name + ": cost volume '" + x.name() + "' has too many elements per displacement"),
              uint32_t(in[0])};
  program.add(std::move(d));
}

}  // namespace dytanvo::rt::ops
