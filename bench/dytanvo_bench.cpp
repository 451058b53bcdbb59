// Whole frame-pair latency of DytanVO on the chosen Vulkan device: warm-up, then N timed pairs;
// per stage (matching, each pose pass, host upload/readback) median / min / max milliseconds
// from device timestamps, the achieved GFLOP/s from the networks' MAC counts, the end-to-end
// wall time per pair, the arena and weight sizes; as a table and as JSON. With --peers, the same
// networks and sizes in PyTorch on the CPU with the same thread count, in the same run.
// Random weights by default (latency does not depend on the values), or the real files.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "bench_util.h"
#include "dytanvo/frames.h"
#include "dytanvo/manifests.h"
#include "dytanvo/odometry.h"
#include "runtime/weights/safetensors.h"

namespace {

using namespace dytanvo;
using Clock = std::chrono::steady_clock;

// Random weights for a manifest, scaled by 1/sqrt(fan-in) so activations stay finite and
// normal (denormals or NaNs would distort CPU timings).
std::filesystem::path write_random_weights(const std::vector<weights::ExpectedTensor>& manifest,
                                           const std::filesystem::path& path, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  std::vector<std::vector<float>> data;
  std::vector<weights::TensorToWrite> tensors;
  for (const auto& t : manifest) {
    int64_t n = 1, fan_in = 1;
    for (size_t i = 0; i < t.shape.size(); ++i) n *= t.shape[i], fan_in *= i ? t.shape[i] : 1;
    const float scale = t.shape.size() > 1 ? 1.0f / std::sqrt(float(fan_in)) : 0.01f;
    auto& v = data.emplace_back(size_t(n));
    for (float& x : v) x = normal(rng) * scale;
  }
  for (size_t i = 0; i < manifest.size(); ++i)
    tensors.push_back({manifest[i].name, weights::DType::F32, manifest[i].shape,
                       std::as_bytes(std::span<const float>(data[i]))});
  weights::write_safetensors(path, tensors, {{"content", "random weights for dytanvo-bench"}});
  return path;
}


}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"DytanVO frame-pair latency on a Vulkan device, with PyTorch CPU side by side"};
  std::string size = "448x640", flow_path, pose_path, json_path, python = DYTANVO_PYTHON_PATH;
  int threads = 0, pairs = 5, warmup = 1;
  bool peers = false;
  app.add_option("--size", size, "network input HxW")->capture_default_str();
  app.add_option("--pairs", pairs, "timed frame pairs")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--warmup", warmup, "untimed frame pairs first")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--threads", threads, "lavapipe threads (LP_NUM_THREADS) and PyTorch threads; default: all cores");
  app.add_option("--flow-weights", flow_path, "real matching-network weights (default: random)");
  app.add_option("--pose-weights", pose_path, "real pose-network weights (default: random)");
  app.add_flag("--peers", peers, "also time the same networks in PyTorch on the CPU");
  app.add_option("--json", json_path, "write the results as JSON");
  app.add_option("--python", python, "Python with torch, for --peers");
  CLI11_PARSE(app, argc, argv);

  try {
    threads = bench::configure_lavapipe_threads(threads);
    const NetworkSize network = parse_size_option(size);
    OdometryConfig config;
    config.height = network.height;
    config.width = network.width;
    config.profile = true;
    const auto tmp = std::filesystem::temp_directory_path();
    if (flow_path.empty()) flow_path = write_random_weights(manifests::pwc(), tmp / "dytanvo-bench-pwc.safetensors", 1);
    if (pose_path.empty()) pose_path = write_random_weights(manifests::pose(), tmp / "dytanvo-bench-pose.safetensors", 2);
    const auto flow = weights::WeightStore::open(flow_path), pose = weights::WeightStore::open(pose_path);

    rt::Context ctx;
    Odometry vo(ctx, flow, pose, config);
    const int H = config.height, W = config.width, h = H / 4, w = W / 4;
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> pixel(0.0f, 1.0f);
    std::vector<float> frame(size_t(3) * H * W), mask(size_t(h) * w, 0.0f), intr(size_t(2) * h * w, 0.1f);
    for (float& v : frame) v = pixel(rng);
    vo.set_intrinsics(intr);
    vo.begin(frame);

    std::map<std::string, std::vector<double>> stage_ms;
    std::vector<double> wall_ms;
    for (int i = 0; i < warmup + pairs; ++i) {
      for (size_t k = 0; k < frame.size(); k += 97) frame[k] = pixel(rng);  // a new frame each pair
      const auto t0 = Clock::now();
      vo.step(frame, mask);
      const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      if (i < warmup) continue;
      wall_ms.push_back(ms);
      double device = 0;
      for (const auto& s : vo.stage_times()) stage_ms[s.name].push_back(s.ms), device += s.ms;
      stage_ms["host upload + readback + submit"].push_back(ms - device);
    }

    std::printf("device: %s (%s)\ndriver: %s\nthreads: %d   commit: %s   size: %dx%d   pairs: %d (+%d warm-up)\n",
                ctx.info().name.c_str(), ctx.info().type.c_str(), ctx.info().driver.c_str(), threads,
                bench::git_commit().c_str(), H, W, pairs, warmup);
    const uint64_t device_bytes = vo.arena_bytes() + vo.scratch_bytes() + vo.weight_bytes();
    std::printf("arena %.1f MiB, scratch %.1f MiB, weights %.1f MiB: %.1f MiB of device memory\n\n",
                vo.arena_bytes() / 1048576.0, vo.scratch_bytes() / 1048576.0, vo.weight_bytes() / 1048576.0,
                device_bytes / 1048576.0);
    nlohmann::json peer;
    if (peers) {
      nlohmann::json req = {{"threads", threads}, {"height", H}, {"width", W}, {"pairs", pairs}, {"warmup", warmup}};
      peer = bench::run_json_command(python + " " + DYTANVO_BENCH_DIR "/peers/torch_vo.py", req.dump());
    }
    std::printf("%-34s %10s %10s %10s %9s", "stage", "median ms", "min ms", "max ms", "GFLOP/s");
    if (peers) std::printf(" %10s %8s", "torch ms", "speedup");
    std::printf("\n");
    nlohmann::json out = {{"device", ctx.info().name}, {"driver", ctx.info().driver}, {"threads", threads},
                          {"commit", bench::git_commit()}, {"size", size}, {"arena_bytes", vo.arena_bytes()},
                          {"weight_bytes", vo.weight_bytes()}, {"scratch_bytes", vo.scratch_bytes()},
                          {"device_bytes", device_bytes}, {"stages", nlohmann::json::object()}};
    auto row = [&](const std::string& name, const std::vector<double>& v, double macs, const char* peer_key) {
      const auto s = bench::stats(v);
      std::printf("%-34s %10.2f %10.2f %10.2f", name.c_str(), s.median, s.min, s.max);
      if (macs > 0)
        std::printf(" %9.2f", 2 * macs / (s.median * 1e6));
      else
        std::printf(" %9s", "");
      nlohmann::json j = {{"median_ms", s.median}, {"min_ms", s.min}, {"max_ms", s.max}};
      if (macs > 0) j["gflops"] = 2 * macs / (s.median * 1e6);
      if (peers && peer_key && peer.contains(peer_key)) {
        const double t = peer[peer_key].get<double>();
        std::printf(" %10.2f %7.2fx", t, t / s.median);
        j["torch_ms"] = t;
      }
      std::printf("\n");
      out["stages"][name] = j;
    };
    for (const auto& [name, v] : stage_ms) {
      const bool matching = name == "matching", pose_pass = name.rfind("pose", 0) == 0;
      row(name, v, matching ? vo.matcher_macs() : pose_pass ? vo.pose_macs() : 0,
          matching ? "matching_ms" : pose_pass ? "pose_ms" : nullptr);
    }
    row("end to end, 1 iteration (wall)", wall_ms, vo.matcher_macs() + vo.pose_macs(), "pair_ms");
    std::printf("end to end, 2 and 3 iterations: n/a (the segmentation network is not implemented yet)\n");
    if (!json_path.empty()) std::ofstream(json_path) << out.dump(2) << "\n";
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dytanvo-bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
