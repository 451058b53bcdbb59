#include "support/op_check.h"

#include <cmath>

namespace dytanvo::test {
namespace {

constexpr float kFp16Max = 65504.0f;

// fp16 storage can hold the case only if every input is finite or infinite within its range.
bool fits_fp16(const FixtureCase& c, const std::vector<std::string>& names) {
  for (const auto& name : names)
    for (float v : c.floats(name))
      if (std::isnan(v) || (std::isfinite(v) && std::fabs(v) > kFp16Max)) return false;
  return true;
}

void run_variant(const FixtureCase& c, const OpCheck& check, const OpVariant& variant, const std::string& what) {
  std::vector<std::unique_ptr<rt::ScopedTuning>> tuning;
  for (const auto& [name, value] : variant.tuning) tuning.push_back(std::make_unique<rt::ScopedTuning>(context(), name, value));
  rt::Program program(context(), "op_check", variant.storage);
  Tensors in, out;
  std::map<std::string, GuardedOutput> guarded;
  for (const auto& name : check.inputs) {
    const rt::Dims dims = c.dims(name);
    if (dims.rank() > 4)
      in[name] = program.persistent_nd(dims, name);
    else
      in[name] = check.make_input ? check.make_input(program, name, c.shape(name)) : program.persistent(c.shape(name), name);
  }
  for (const auto& name : check.outputs) {
    const rt::Dims dims = c.dims(name);
    if (dims.rank() > 4) {
      guarded[name] = guarded_volume(program, dims, name, check.aligned_volumes ? kGuard + 1 : kGuard);
      out[name] = guarded[name].view;
      continue;
    }
    const auto slice = check.output_slices.find(name);
    const auto [before, after] = slice == check.output_slices.end() ? std::pair<int, int>{0, 0} : slice->second;
    guarded[name] = guarded_output(program, c.shape(name), name, before, after);
    out[name] = guarded[name].view;
  }
  check.record(program, in, out);
  program.finalize();
  for (const auto& name : check.inputs) program.write(in[name], c.floats(name));
  for (const auto& [name, g] : guarded) plant_sentinels(program, g);
  program.run();
  const double rtol = variant.storage == rt::Element::F16 ? check.rtol_fp16 : check.rtol;
  for (auto& [name, g] : guarded)
    expect_close(read_checked(program, g), c.floats(name), rtol, what + " " + name + " (" + variant.name + ")");
}

}  // namespace

std::vector<OpVariant> op_variants(const rt::Context& ctx) {
  const rt::Tuning& t = ctx.tuning();
  const rt::DeviceInfo& info = ctx.info();
  std::vector<OpVariant> v{{"default", rt::Element::F32, {}}};
  if (t.wide_stores) v.push_back({"plain stores", rt::Element::F32, {{"DYTANVO_WIDE_STORES", "0"}}});
  if (t.claimed_work) v.push_back({"plain grid", rt::Element::F32, {{"DYTANVO_CLAIMED_WORK", "0"}}});
  if (info.is_cpu() && info.subgroup_shuffle && t.conv_shuffle.value_or(true))
    v.push_back({"no shuffles", rt::Element::F32, {{"DYTANVO_CONV_SHUFFLE", "0"}}});
  if (info.fp16_storage) v.push_back({"fp16", rt::Element::F16, {}});
  return v;
}

void check_op(const FixtureCase& c, const OpCheck& check, const std::string& what) {
  for (const OpVariant& variant : op_variants(context())) {
    if (variant.storage == rt::Element::F16 && (check.rtol_fp16 <= 0 || !fits_fp16(c, check.inputs))) continue;
    run_variant(c, check, variant, what);
  }
}

}  // namespace dytanvo::test
