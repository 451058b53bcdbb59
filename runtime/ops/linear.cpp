#include "runtime/ops/linear.h"

#include <algorithm>
#include <vector>

#include "runtime/context.h"
#include "runtime/error.h"
#include "runtime/ops/checks.h"

namespace dytanvo::rt::ops {
namespace {

constexpr int kOutputsPerGroup = 8;

// Lanes that split the K (= in) loop of each output: the workgroup is 8 outputs x k_split
// lanes. On GPUs large `in` gets up to 32 partial sums per output (256 lanes), small `in`
// fewer. On CPU devices (lavapipe) one 8-lane workgroup (one SIMD row) per 8 outputs with no
// split measured fastest: the x loads are then uniform and no barrier is needed (1536 -> 128:
// ~0.55 ms against ~0.8 ms with a 32-way split, on a loaded 2-core machine).
uint32_t auto_k_split(const Context& ctx, int in) {
  if (ctx.info().is_cpu()) return 1;
  uint32_t ks = 1;
  while (ks < 32 && int(ks * 2) * 48 <= in) ks *= 2;
  return ks;
}

}  // namespace

LinearWeights linear_weights(Program& program, const std::string& name, std::span<const float> weight,
                             std::span<const float> bias, int out, int in) {
  if (out <= 0 || in <= 0) throw RuntimeError(name + ": linear needs in > 0 and out > 0");
  expect_size(name + ".weight", weight.size(), size_t(out) * in);
  if (!bias.empty()) expect_size(name + ".bias", bias.size(), size_t(out));
  const int outp = (out + kOutputsPerGroup - 1) / kOutputsPerGroup * kOutputsPerGroup;
  const int kq = (in + 3) / 4;
  std::vector<float> packed(size_t(kq) * outp * 4, 0.0f);
  for (int o = 0; o < out; ++o)
    for (int k = 0; k < in; ++k) packed[(size_t(k / 4) * outp + o) * 4 + k % 4] = weight[size_t(o) * in + k];
  LinearWeights w;
  w.packed = program.constant({1, 1, kq, outp * 4}, name + ".weight", std::move(packed));
  std::vector<float> b(bias.begin(), bias.end());
  if (b.empty()) b.assign(size_t(out), 0.0f);
  w.bias = program.constant({1, out, 1, 1}, name + ".bias", std::move(b));
  w.in = in;
  w.out = out;
  return w;
}

void linear(Program& program, const std::string& name, const Tensor& x, const LinearWeights& w, const Tensor& out,
            Epilogue epilogue, int k_split) {
  const int64_t in = int64_t(x.c()) * x.shape().plane();
  if (in != w.in)
    throw RuntimeError(name + ": input '" + x.name() + "' " + x.shape().str() + " has " + std::to_string(in) +
                       " values per item, expected " + std::to_string(w.in));
  const int64_t got = int64_t(out.c()) * out.shape().plane();
  if (out.n() != x.n() || got != w.out)
    throw RuntimeError(name + ": output '" + out.name() + "' has shape " + out.shape().str() + ", expected " +
                       Shape{x.n(), w.out, 1, 1}.str() + " (or any shape with " + std::to_string(w.out) +
                       " values per item)");
  if (k_split < 0 || k_split > 32 || (k_split & (k_split - 1)) != 0)
    throw RuntimeError(name + ": k_split " + std::to_string(k_split) + " must be 0 (auto) or a power of two <= 32");
  const uint32_t ks = k_split ? uint32_t(k_split) : auto_k_split(program.context(), w.in);
  const int outp = w.packed.w() / 4;

  Dispatch d;
  d.name = name;
  d.shader = "linear";
  const uint32_t opg = kOutputsPerGroup;
  d.local_size = {opg * ks, 1, 1};
  d.constants = {ks, opg, uint32_t(epilogue.act)};
  d.bindings = {{out, true}, {x, false, true}, {w.packed, false, true, 4}, {w.bias, false}};
  d.push = {uint32_t(w.in), uint32_t(w.out), uint32_t(outp), uint32_t(x.batch_stride()), uint32_t(out.batch_stride()),
            f32_bits(epilogue.slope)};
  d.groups = {uint32_t((w.out + opg - 1) / opg), uint32_t(x.n()), 1};
  program.add(std::move(d));
}

}  // namespace dytanvo::rt::ops
