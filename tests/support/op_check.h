// One op checked against its fixture in every configuration the device can run, as ncnn's
// test_layer and ggml's test-backend-ops do: the device's own choice, then each shader variant it
// would otherwise not run (plain stores where it takes the wide ones, the plain grid where it
// claims work, conv2d without shuffles where it shuffles) and fp16 storage where supported and the
// case's values fit. Every output is guarded by sentinels, the validation layer is on (GpuTest),
// and NaN / Inf must agree. An op test then only states its cases and how to record the op.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "support/test_support.h"

namespace dytanvo::test {

struct OpVariant {
  std::string name;  // "default", "plain stores", ...
  rt::Element storage = rt::Element::F32;
  std::vector<std::pair<std::string, std::string>> tuning;  // rt::Tuning::apply overrides
};
// The variants of `ctx` (see above).
std::vector<OpVariant> op_variants(const rt::Context& ctx);

using Tensors = std::map<std::string, rt::Tensor>;

struct OpCheck {
  // Fixture tensors the op reads, written before the run: persistent tensors of their shapes, or
  // what `make_input` makes (e.g. a channel slice of a wider tensor). Tensors of rank 5 and 6
  // (cost volumes) are dense persistent tensors, and outputs of those ranks dense guarded volumes
  // starting off a texel, or on one with `aligned_volumes`.
  std::vector<std::string> inputs;
  std::function<rt::Tensor(rt::Program&, const std::string& name, rt::Shape shape)> make_input;
  // Fixture tensors compared with what the op writes into guarded outputs of their shapes, as the
  // channel slice [before, before + c) of a tensor with `output_slices[name]` = (before, after)
  // channels around it where given.
  std::vector<std::string> outputs;
  std::map<std::string, std::pair<int, int>> output_slices;
  // Records the op: `in` and `out` by fixture name.
  std::function<void(rt::Program&, const Tensors& in, const Tensors& out)> record;
  double rtol = 1e-5;       // relative to the largest finite magnitude of each output
  double rtol_fp16 = 0;     // 0: the op is not checked in fp16 storage
  bool aligned_volumes = false;
};

// Runs `check` on `c` in every variant; failures name `what` and the variant.
void check_op(const FixtureCase& c, const OpCheck& check, const std::string& what);

}  // namespace dytanvo::test
