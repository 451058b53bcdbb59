#include "midas_stage.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <random>
#include <unistd.h>
#include <vector>

#include "bench_util.h"
#include "dytanvo/manifests/manifests.h"
#include "dytanvo/nets/midas_net.h"
#include "runtime/weights/safetensors.h"

namespace dytanvo::bench {
namespace {

// Random MiDaS weights (fan-in scaled; BatchNorm scales and variances near 1, the bottlenecks'
// last BatchNorm small, so that 33 residual blocks keep activations normal).
weights::WeightStore random_midas_weights(uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  const auto manifest = manifests::midas();
  std::vector<std::vector<float>> data;
  std::vector<weights::TensorToWrite> tensors;
  for (const auto& t : manifest) {
    int64_t n = 1, fan_in = 1;
    for (size_t i = 0; i < t.shape.size(); ++i) n *= t.shape[i], fan_in *= i ? t.shape[i] : 1;
    auto& v = data.emplace_back(size_t(n));
    const bool vector = t.shape.size() == 1;
    const float scale = vector ? 0.05f : 1.0f / std::sqrt(float(fan_in));
    for (float& x : v) x = normal(rng) * scale;
    if (t.name.ends_with(".running_var"))
      for (float& x : v) x = 1.0f + std::fabs(x);
    if (vector && t.name.ends_with(".weight"))  // BatchNorm scales
      for (float& x : v) x = t.name.find(".bn3.") != std::string::npos ? 0.2f : 1.0f + x;
  }
  for (size_t i = 0; i < manifest.size(); ++i)
    tensors.push_back({manifest[i].name, weights::DType::F32, manifest[i].shape,
                       std::as_bytes(std::span<const float>(data[i]))});
  const auto path = std::filesystem::temp_directory_path() / ("dytanvo-bench-midas-" + std::to_string(getpid()) + ".safetensors");
  weights::write_safetensors(path, tensors, {{"content", "random MiDaS weights for dytanvo-bench"}});
  auto store = weights::WeightStore::open(path);
  std::filesystem::remove(path);  // the store holds its own copy
  return store;
}

}  // namespace

nlohmann::json time_midas(rt::Context& ctx, const MidasStageOptions& o) {
  const auto store = random_midas_weights(3);
  rt::Program program(ctx, "midas_bench", o.fp16 ? rt::Element::F16 : rt::Element::F32);
  MidasNet net(program, store, o.height, o.width);
  rt::Tensor out = program.persistent({1, 1, o.height, o.width}, "depth");
  net.record(out);
  program.finalize(true);
  std::mt19937 rng(5);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  std::vector<float> input(size_t(3) * o.height * o.width);
  for (float& x : input) x = normal(rng);
  std::vector<double> ms;
  std::map<std::string, double> shader_ms;  // the last run's device time per shader variant
  for (int i = 0; i < o.warmup + o.runs; ++i) {
    program.write(net.input(), input);
    const auto t0 = std::chrono::steady_clock::now();
    program.run();
    const double t = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (i >= o.warmup) ms.push_back(t);
  }
  std::vector<std::pair<double, std::string>> dispatches;
  if (ctx.info().timestamps)
    for (const auto& d : program.timings()) shader_ms[d.shader] += d.ms, dispatches.push_back({d.ms, d.name});
  std::sort(dispatches.rbegin(), dispatches.rend());
  nlohmann::json top = nlohmann::json::array();  // every dispatch, costliest first
  for (const auto& [ms, name] : dispatches) top.push_back({{"name", name}, {"ms", ms}});
  nlohmann::json j = {{"ms", ms}, {"macs", net.macs()}, {"weight_bytes", program.constant_bytes()},
                      {"activation_bytes", program.arena_bytes() + program.dedicated_bytes()},
                      {"shader_ms", shader_ms}, {"dispatches", top}};
  if (o.peer) {
    const nlohmann::json request = {{"threads", o.threads}, {"height", o.height}, {"width", o.width},
                                    {"runs", o.runs}, {"warmup", o.warmup}};
    j["torch_ms"] = run_json_command(o.python + " " DYTANVO_BENCH_DIR "/peers/torch_midas.py", request.dump())["midas_ms"];
  }
  return j;
}

}  // namespace dytanvo::bench
