#include "network_stage.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <random>
#include <unistd.h>
#include <vector>

#include "bench_util.h"
#include "random_weights.h"
#include "dytanvo/manifests/manifests.h"
#include "dytanvo/nets/midas_net.h"
#include "dytanvo/nets/vcn_net.h"
#include "runtime/weights/safetensors.h"

namespace dytanvo::bench {
namespace {

// Random weights of `manifest`, read back into a store (which keeps its own copy of the file's data).
weights::WeightStore random_store(const std::vector<weights::ExpectedTensor>& manifest, const std::string& name,
                                  uint32_t seed) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("dytanvo-bench-" + name + "-" + std::to_string(getpid()) + ".safetensors");
  auto store = weights::WeightStore::open(write_random_weights(manifest, path, seed));
  std::filesystem::remove(path);
  return store;
}

// The network recorded into `program`; returns its input tensor and multiply-adds.
struct Recorded {
  rt::Tensor input;
  double macs = 0;
};
Recorded record(rt::Program& program, const weights::WeightStore& store, const StageOptions& o,
                std::shared_ptr<void>& keep_alive) {
  if (o.network == "midas") {
    auto net = std::make_shared<MidasNet>(program, store, o.height, o.width);
    net->record(program.persistent({1, 1, o.height, o.width}, "depth"));
    keep_alive = net;
    return {net->input(), net->macs()};
  }
  auto net = std::make_shared<VcnNet>(program, store, manifests::SegnetVariant::SceneFlow, o.height, o.width);
  net->record(net->make_outputs());
  keep_alive = net;
  return {net->input(), net->macs()};
}

}  // namespace

nlohmann::json time_stage(rt::Context& ctx, const StageOptions& o) {
  if (o.network != "midas" && o.network != "vcn") throw std::runtime_error("unknown stage network '" + o.network + "'");
  const auto store = random_store(o.network == "midas" ? manifests::midas() : manifests::segnet(manifests::SegnetVariant::SceneFlow),
                                  o.network, 3);
  rt::Program program(ctx, o.network + "_bench", o.fp16 ? rt::Element::F16 : rt::Element::F32);
  std::shared_ptr<void> net;
  const Recorded r = record(program, store, o, net);
  program.finalize(true);
  std::mt19937 rng(5);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  std::vector<float> input(size_t(r.input.dims().numel()));
  for (float& x : input) x = normal(rng);
  std::vector<double> ms;
  std::map<std::string, double> shader_ms;  // the last run's device time per shader variant
  for (int i = 0; i < o.warmup + o.runs; ++i) {
    program.write(r.input, input);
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
  nlohmann::json j = {{"ms", ms}, {"macs", r.macs}, {"weight_bytes", program.constant_bytes()},
                      {"activation_bytes", program.arena_bytes() + program.dedicated_bytes()},
                      {"shader_ms", shader_ms}, {"dispatches", top}};
  if (o.peer) {
    const nlohmann::json request = {{"network", o.network}, {"threads", o.threads}, {"height", o.height},
                                    {"width", o.width}, {"runs", o.runs}, {"warmup", o.warmup}};
    j["torch_ms"] = run_json_command(o.python + " " DYTANVO_BENCH_DIR "/peers/torch_stage.py", request.dump())["ms"];
  }
  return j;
}

}  // namespace dytanvo::bench
