// Whole frame-pair latency of DytanVO on the chosen Vulkan device: warm-up, then N timed pairs;
// per stage (matching, each pose pass, host upload/readback) median / min / max milliseconds
// from device timestamps, the achieved GFLOP/s from the networks' MAC counts, the end-to-end
// wall time per pair, the arena and weight sizes; as a table and as JSON. With --peers, the same
// networks and sizes in PyTorch on the CPU with the same thread count, in the same run; with
// --rounds N our pairs and PyTorch's alternate N times, and each round's speedup is reported
// with their median (on a shared machine the load shifts between the two halves of one round far
// less than over a whole run).
// Random weights by default (latency does not depend on the values), or the real files.
// With --fp16 the program stores its tensors as fp16, and the outputs of fp16 and fp32 programs
// fed the same frames are compared (the accuracy of the fp16 mode).
#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include <unistd.h>

#include "bench_util.h"
#include "network_stage.h"
#include "loop_stage.h"
#include "random_weights.h"
#include "dytanvo/nets/midas_net.h"
#include "dytanvo/nets/vcn_net.h"
#include "dytanvo/input/frames.h"
#include "dytanvo/manifests/manifests.h"
#include "dytanvo/odometry.h"
#include "runtime/ops/winograd.h"
#include "runtime/weights/safetensors.h"

namespace {

using namespace dytanvo;
using Clock = std::chrono::steady_clock;

// A single-network row (MiDaS or the VCN): its time per run, GFLOP/s, PyTorch's time, and its
// device memory.
nlohmann::json print_stage(rt::Context& ctx, const std::string& network, const std::string& size, int warmup, int runs,
                           bool fp16, int threads, bool peers, const std::string& python) {
  bench::StageOptions o;
  o.network = network;
  const size_t x = size.find('x');
  if (x == std::string::npos) throw std::runtime_error("--" + network + "-size expects HxW, got '" + size + "'");
  o.height = std::stoi(size.substr(0, x));
  o.width = std::stoi(size.substr(x + 1));
  if (network == "midas") MidasNet::check_size(o.height, o.width);
  else VcnNet::check_size(o.height, o.width);
  o.warmup = warmup, o.runs = runs, o.fp16 = fp16, o.threads = threads, o.peer = peers, o.python = python;
  nlohmann::json j = bench::time_stage(ctx, o);
  const auto s = bench::stats(j["ms"].get<std::vector<double>>());
  const double macs = j["macs"].get<double>();
  std::printf("%-34s %10.2f %10.2f %10.2f %9.2f", (network + " " + size).c_str(), s.median, s.min, s.max,
              2 * macs / (s.median * 1e6));
  if (j.contains("torch_ms")) std::printf(" %10.2f %7.2fx", j["torch_ms"].get<double>(), j["torch_ms"].get<double>() / s.median);
  std::printf("\n%s: %.1f GMAC per run, weights %.1f MiB, activations %.1f MiB\n", network.c_str(), macs * 1e-9,
              j["weight_bytes"].get<double>() / 1048576.0, j["activation_bytes"].get<double>() / 1048576.0);
  for (const auto& [shader, ms] : j["shader_ms"].items())
    std::printf("  %s device time in %-28s %10.1f ms\n", network.c_str(), shader.c_str(), ms.get<double>());
  for (size_t i = 0; i < std::min<size_t>(12, j["dispatches"].size()); ++i)
    std::printf("  %s dispatch %-52s %10.1f ms\n", network.c_str(), j["dispatches"][i]["name"].get<std::string>().c_str(),
                j["dispatches"][i]["ms"].get<double>());
  j["median_ms"] = s.median, j["min_ms"] = s.min, j["max_ms"] = s.max, j["gflops"] = 2 * macs / (s.median * 1e6);
  return j;
}

// Random frames at the network size: a fresh image, then a few pixels changed per pair; and the
// constant mask and intrinsics layer fed with them.
struct SyntheticInput {
  SyntheticInput(int H, int W, uint32_t seed)
      : rng(seed), frame(size_t(3) * H * W), mask(size_t(H / 4) * (W / 4), 0.0f), intrinsics(size_t(2) * (H / 4) * (W / 4), 0.1f) {
    for (float& v : frame) v = pixel(rng);
  }
  const std::vector<float>& next() {
    for (size_t k = 0; k < frame.size(); k += 97) frame[k] = pixel(rng);
    return frame;
  }
  std::mt19937 rng;
  std::uniform_real_distribution<float> pixel{0.0f, 1.0f};
  std::vector<float> frame, mask, intrinsics;
};

// Largest and RMS difference of `got` from `want`, and want's largest magnitude.
struct Difference {
  double max_abs = 0, rms = 0, max_ref = 0;
  void keep_worst(const Difference& o) {
    max_abs = std::max(max_abs, o.max_abs), rms = std::max(rms, o.rms), max_ref = std::max(max_ref, o.max_ref);
  }
};
Difference difference(const std::vector<float>& got, const std::vector<float>& want) {
  Difference d;
  for (size_t i = 0; i < want.size(); ++i) {
    const double e = std::fabs(double(got[i]) - want[i]);
    d.max_abs = std::max(d.max_abs, e);
    d.rms += e * e;
    d.max_ref = std::max(d.max_ref, std::fabs(double(want[i])));
  }
  d.rms = want.empty() ? 0 : std::sqrt(d.rms / want.size());
  return d;
}

// Runs an fp32 and an fp16 program on the same `pairs` frame pairs and reports how far the fp16
// flow (in pixels at 1/4 resolution) and motion are from the fp32 ones.
nlohmann::json fp16_accuracy(rt::Context& ctx, const weights::WeightStore& flow, const weights::WeightStore& pose,
                             OdometryConfig config, int pairs) {
  config.profile = false;
  config.keep_flow = true;
  config.fp16 = false;
  Odometry fp32(ctx, flow, pose, config);
  config.fp16 = true;
  Odometry fp16(ctx, flow, pose, config);
  SyntheticInput in(config.height, config.width, 5);
  for (Odometry* vo : {&fp32, &fp16}) {
    vo->set_intrinsics(in.intrinsics);
    vo->begin(in.frame);
  }
  Difference flow_worst, motion_worst;
  for (int i = 0; i < pairs; ++i) {
    const auto& frame = in.next();
    const PairResult want = fp32.step(frame, in.mask), got = fp16.step(frame, in.mask);
    flow_worst.keep_worst(difference(got.flow, want.flow));
    motion_worst.keep_worst(difference(got.motion, want.motion));
  }
  // The flow is read back in px/20 at 1/4 resolution; x20 gives pixels there.
  return {{"pairs", pairs},
          {"flow_max_abs_px", flow_worst.max_abs * 20}, {"flow_rms_px", flow_worst.rms * 20},
          {"flow_max_px", flow_worst.max_ref * 20},
          {"motion_max_abs", motion_worst.max_abs}, {"motion_max", motion_worst.max_ref}};
}

// Each round's PyTorch time over ours (both timed back to back), per network, and their median:
// a ratio the machine's shifting load hardly moves, unlike the run-wide medians above.
void print_paired_speedups(const nlohmann::json& rounds, nlohmann::json& out) {
  std::printf("\nspeedup over PyTorch per round (%zu rounds, ours then PyTorch in each):\n", rounds.size());
  for (const auto& [label, key] : {std::pair{"matching", "matching_ms"}, std::pair{"pose1", "pose_ms"},
                                   std::pair{"end to end, 1 iteration", "pair_ms"}}) {
    std::vector<double> ratios;
    for (const auto& r : rounds)
      if (r["ours"].contains(key) && r["torch"].contains(key))
        ratios.push_back(r["torch"][key].get<double>() / r["ours"][key].get<double>());
    if (ratios.empty()) continue;
    const auto s = bench::stats(ratios);
    std::printf("  %-26s median %.2fx  (", label, s.median);
    for (size_t i = 0; i < ratios.size(); ++i) std::printf("%s%.2f", i ? " " : "", ratios[i]);
    std::printf(")\n");
    out["paired_speedup"][label] = {{"median", s.median}, {"min", s.min}, {"max", s.max}, {"rounds", ratios}};
  }
}

}  // namespace

// --loop: the whole pair per pass count, per stage, with the PyTorch pipeline's times.
nlohmann::json print_loop(rt::Context& ctx, const weights::WeightStore& flow, const weights::WeightStore& pose,
                          const std::string& raw, const NetworkSize& network, const std::vector<int>& iterations,
                          int warmup, int pairs, int threads, bool peers, const std::string& python) {
  bench::LoopOptions o;
  const auto x = raw.find('x');
  if (x == std::string::npos) throw std::runtime_error("--loop-raw " + raw + ": expected WxH");
  o.raw_width = std::stoi(raw.substr(0, x)), o.raw_height = std::stoi(raw.substr(x + 1));
  o.height = network.height, o.width = network.width;
  o.iterations = iterations, o.warmup = warmup, o.pairs = pairs, o.threads = threads, o.peer = peers, o.python = python;
  const nlohmann::json result = bench::time_loop(ctx, flow, pose, o);
  std::printf("\nthe whole pair, raw %s (segmentation at ceil64(1.2x)), %d pairs (+%d warm-up), median ms:\n", raw.c_str(),
              pairs, warmup);
  for (const auto& r : result) {
    const double pair = r["pair_ms"].get<double>();
    std::printf("%d pass%s: pair %.1f ms, device memory %.1f MiB", r["iterations"].get<int>(),
                r["iterations"].get<int>() == 1 ? "" : "es", pair, r["device_bytes"].get<double>() / 1048576.0);
    if (r.contains("torch"))
      std::printf("; PyTorch pipeline %.1f ms (%.2fx)", r["torch"]["pair_ms"].get<double>(),
                  r["torch"]["pair_ms"].get<double>() / pair);
    std::printf("\n");
    for (const auto& [name, ms] : r["stages"].items()) std::printf("    %-28s %10.2f\n", name.c_str(), ms.get<double>());
    if (r.contains("torch"))
      std::printf("    PyTorch: matching %.1f, VCN %.1f, MiDaS %.1f, loop %.1f\n", r["torch"]["matching_ms"].get<double>(),
                  r["torch"]["vcn_ms"].get<double>(), r["torch"]["midas_ms"].get<double>(),
                  r["torch"]["loop_ms"].get<double>());
  }
  return result;
}

int main(int argc, char** argv) {
  CLI::App app{"DytanVO frame-pair latency on a Vulkan device, with PyTorch CPU side by side"};
  std::string size = "448x640", flow_path, pose_path, json_path, python = DYTANVO_PYTHON_PATH;
  int threads = 0, pairs = 5, warmup = 1, rounds = 1;
  bool peers = false, fp16 = false;
  app.add_option("--size", size, "network input HxW")->capture_default_str();
  app.add_option("--pairs", pairs, "timed frame pairs")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--warmup", warmup, "untimed frame pairs first")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--threads", threads, "lavapipe threads (LP_NUM_THREADS) and PyTorch threads; default: all cores");
  app.add_option("--flow-weights", flow_path, "real matching-network weights (default: random)");
  app.add_option("--pose-weights", pose_path, "real pose-network weights (default: random)");
  app.add_flag("--peers", peers, "also time the same networks in PyTorch on the CPU");
  app.add_option("--rounds", rounds,
                 "with --peers: alternate our pairs (warm-up included) and PyTorch's this many times, and report "
                 "each round's speedup and their median")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("--fp16", fp16, "fp16 storage of every tensor; also reports its accuracy against fp32");
  bool midas = false;
  std::string midas_size = "448x576";
  app.add_flag("--midas", midas, "also time MiDaS (random weights) at --midas-size, with PyTorch's with --peers");
  app.add_option("--midas-size", midas_size, "MiDaS input HxW (multiples of 32)")->capture_default_str();
  bool vcn = false;
  std::string vcn_size = "576x768";
  app.add_flag("--vcn", vcn, "also time SegNet's forward_VCN (random weights) at --vcn-size, with PyTorch's with --peers");
  app.add_option("--vcn-size", vcn_size, "VCN input HxW (the segmentation size: multiples of 64)")->capture_default_str();
  bool loop = false;
  std::string loop_raw = "640x480";
  std::vector<int> loop_iterations{1, 2, 3};
  app.add_flag("--loop", loop,
               "also time the whole DytanVO pair (all four networks, random weights) at --loop-iterations passes, "
               "with PyTorch's pipeline from the spec with --peers");
  app.add_option("--loop-raw", loop_raw, "raw frame size WxH for --loop (segmentation at ceil64(1.2x))")
      ->capture_default_str();
  app.add_option("--loop-iterations", loop_iterations, "pass counts for --loop")->capture_default_str()->delimiter(',');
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
    config.fp16 = fp16;
    // Per-process file names: bench/compare_builds.sh runs two benches at once.
    const auto tmp = std::filesystem::temp_directory_path();
    const std::string tag = std::to_string(getpid());
    std::vector<std::filesystem::path> written;
    if (flow_path.empty())
      flow_path = written.emplace_back(bench::write_random_weights(manifests::pwc(), tmp / ("dytanvo-bench-pwc-" + tag + ".safetensors"), 1));
    if (pose_path.empty())
      pose_path = written.emplace_back(bench::write_random_weights(manifests::pose(), tmp / ("dytanvo-bench-pose-" + tag + ".safetensors"), 2));
    const auto flow = weights::WeightStore::open(flow_path), pose = weights::WeightStore::open(pose_path);
    for (const auto& f : written) std::filesystem::remove(f);  // the stores hold their own copies

    rt::Context ctx;
    Odometry vo(ctx, flow, pose, config);
    const int H = config.height, W = config.width;
    SyntheticInput in(H, W, 3);
    vo.set_intrinsics(in.intrinsics);
    vo.begin(in.frame);

    std::map<std::string, std::vector<double>> stage_ms;
    std::vector<double> wall_ms;
    // One round: warm-up, then `pairs` timed pairs; returns its medians under PyTorch's keys.
    auto time_round = [&]() {
      std::map<std::string, std::vector<double>> round;
      for (int i = 0; i < warmup + pairs; ++i) {
        const auto& frame = in.next();  // a new frame each pair
        const auto t0 = Clock::now();
        vo.step(frame, in.mask);
        const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        if (i < warmup) continue;
        wall_ms.push_back(ms), round["pair_ms"].push_back(ms);
        double device = 0;
        for (const auto& s : vo.stage_times()) {
          stage_ms[s.name].push_back(s.ms), device += s.ms;
          if (s.name == "matching") round["matching_ms"].push_back(s.ms);
          if (s.name == "pose1") round["pose_ms"].push_back(s.ms);
        }
        stage_ms["host upload + readback + submit"].push_back(ms - device);
      }
      nlohmann::json medians;
      for (const auto& [key, v] : round) medians[key] = bench::stats(v).median;
      return medians;
    };
    const nlohmann::json peer_request = {{"threads", threads}, {"height", H}, {"width", W}, {"pairs", pairs},
                                         {"warmup", warmup}};
    nlohmann::json round_log = nlohmann::json::array();
    for (int r = 0; r < (peers ? rounds : 1); ++r) {
      nlohmann::json entry = {{"ours", time_round()}};
      if (peers)
        entry["torch"] = bench::run_json_command(python + " " + DYTANVO_BENCH_DIR "/peers/torch_vo.py", peer_request.dump());
      round_log.push_back(entry);
    }

    std::printf("device: %s (%s)\ndriver: %s\nthreads: %d   commit: %s   size: %dx%d   pairs: %d (+%d warm-up)   "
                "storage: %s\n",
                ctx.info().name.c_str(), ctx.info().type.c_str(), ctx.info().driver.c_str(), threads,
                bench::git_commit().c_str(), H, W, pairs, warmup, fp16 ? "fp16" : "fp32");
    const uint64_t device_bytes = vo.arena_bytes() + vo.scratch_bytes() + vo.weight_bytes();
    const int position_group = rt::ops::winograd_position_group(ctx);
    std::printf("arena %.1f MiB, scratch %.1f MiB, weights %.1f MiB: %.1f MiB of device memory%s; "
                "Winograd positions in sets of %d\n\n",
                vo.arena_bytes() / 1048576.0, vo.scratch_bytes() / 1048576.0, vo.weight_bytes() / 1048576.0,
                device_bytes / 1048576.0,
                ctx.info().host_pointer_import ? " (buffers of 2 MiB and more in huge-page host memory)" : "",
                position_group);
    // PyTorch's time per stage: the median of its rounds' medians.
    nlohmann::json peer;
    for (const char* key : {"matching_ms", "pose_ms", "pair_ms"}) {
      std::vector<double> v;
      for (const auto& r : round_log)
        if (r.contains("torch") && r["torch"].contains(key)) v.push_back(r["torch"][key].get<double>());
      if (!v.empty()) peer[key] = bench::stats(v).median;
    }
    std::printf("%-34s %10s %10s %10s %9s", "stage", "median ms", "min ms", "max ms", "GFLOP/s");
    if (peers) std::printf(" %10s %8s", "torch ms", "speedup");
    std::printf("\n");
    nlohmann::json out = {{"device", ctx.info().name}, {"driver", ctx.info().driver}, {"threads", threads},
                          {"commit", bench::git_commit()}, {"size", size}, {"storage", fp16 ? "fp16" : "fp32"},
                          {"arena_bytes", vo.arena_bytes()},
                          {"weight_bytes", vo.weight_bytes()}, {"scratch_bytes", vo.scratch_bytes()},
                          {"device_bytes", device_bytes}, {"huge_pages", ctx.info().host_pointer_import},
                          {"winograd_position_group", position_group},
                          {"stages", nlohmann::json::object()}};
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
    if (loop) out["loop"] = print_loop(ctx, flow, pose, loop_raw, network, loop_iterations, warmup, pairs, threads, peers,
                                       python);
    if (midas) out["midas"] = print_stage(ctx, "midas", midas_size, warmup, pairs, fp16, threads, peers, python);
    if (vcn) out["vcn"] = print_stage(ctx, "vcn", vcn_size, warmup, pairs, fp16, threads, peers, python);
    if (peers && rounds > 1) print_paired_speedups(round_log, out);
    out["rounds"] = round_log;
    if (fp16) {
      const nlohmann::json a = fp16_accuracy(ctx, flow, pose, config, 3);
      std::printf("\nfp16 against fp32, same frames (%d pairs): flow max |error| %.4f px (RMS %.4f px; flow up to %.2f px), "
                  "motion max |error| %.3g (values up to %.3g)\n",
                  a["pairs"].get<int>(), a["flow_max_abs_px"].get<double>(), a["flow_rms_px"].get<double>(),
                  a["flow_max_px"].get<double>(), a["motion_max_abs"].get<double>(), a["motion_max"].get<double>());
      out["fp16_accuracy"] = a;
    }
    if (!json_path.empty()) std::ofstream(json_path) << out.dump(2) << "\n";
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dytanvo-bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
