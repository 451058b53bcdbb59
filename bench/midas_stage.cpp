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
#include "random_weights.h"
#include "dytanvo/manifests/manifests.h"
#include "dytanvo/nets/midas_net.h"
#include "runtime/weights/safetensors.h"

namespace dytanvo::bench {
namespace {

// Random MiDaS weights, read back into a store (which keeps its own copy of the file's data).
weights::WeightStore random_midas_weights(uint32_t seed) {
  const auto path =
      std::filesystem::temp_directory_path() / ("dytanvo-bench-midas-" + std::to_string(getpid()) + ".safetensors");
  auto store = weights::WeightStore::open(write_random_weights(manifests::midas(), path, seed));
  std::filesystem::remove(path);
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
