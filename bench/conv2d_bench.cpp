// conv2d micro-benchmark: every convolution PWC-Net runs at 448x640, timed on the chosen
// Vulkan device (device timestamps), reported as GFLOP/s, as a fraction of the CPU's fp32 peak
// (measured on CPU devices, with lavapipe's own multiply-then-add ceiling beside it), and, with
// --peers, next to PyTorch's CPU time for the same convolution with the same thread count,
// measured in the same run.
#include <CLI/CLI.hpp>

#include <cctype>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <random>

#include "bench_util.h"
#include "cpu_peak.h"
#include "runtime/context.h"
#include "runtime/ops/conv2d.h"
#include "runtime/ops/winograd.h"
#include "runtime/program.h"

namespace {

using namespace dytanvo;

struct ConvShape {
  const char* name;
  int cin, cout, h, w, stride, dilation;
  bool leaky;
  int batch = 1;  // images per dispatch (the VCN's spatial convolutions run over U*V of them)
};

// Input sizes are those of the layer's input at the default 448x640 network input.
std::vector<ConvShape> pwc_shapes() {
  std::vector<ConvShape> s = {
      {"conv1a", 3, 16, 448, 640, 2, 1, true},    {"conv1aa", 16, 16, 224, 320, 1, 1, true},
      {"conv1b", 16, 16, 224, 320, 1, 1, true},   {"conv2a", 16, 32, 224, 320, 2, 1, true},
      {"conv2aa", 32, 32, 112, 160, 1, 1, true},  {"conv2b", 32, 32, 112, 160, 1, 1, true},
      {"conv3a", 32, 64, 112, 160, 2, 1, true},   {"conv3aa", 64, 64, 56, 80, 1, 1, true},
      {"conv3b", 64, 64, 56, 80, 1, 1, true},     {"conv4a", 64, 96, 56, 80, 2, 1, true},
      {"conv4aa", 96, 96, 28, 40, 1, 1, true},    {"conv4b", 96, 96, 28, 40, 1, 1, true},
      {"conv5a", 96, 128, 28, 40, 2, 1, true},    {"conv5aa", 128, 128, 14, 20, 1, 1, true},
      {"conv5b", 128, 128, 14, 20, 1, 1, true},   {"conv6aa", 128, 196, 14, 20, 2, 1, true},
      {"conv6a", 196, 196, 7, 10, 1, 1, true},    {"conv6b", 196, 196, 7, 10, 1, 1, true},
  };
  // Decoder levels 6..2: level input channels, grid size.
  const struct { int level, in, h, w; } levels[] = {{6, 81, 7, 10}, {5, 213, 14, 20}, {4, 181, 28, 40}, {3, 149, 56, 80}, {2, 117, 112, 160}};
  static std::vector<std::string> names;  // keeps the c_str()s alive
  names.reserve(64);
  const int growth[] = {128, 128, 96, 64, 32};
  for (const auto& l : levels) {
    int cin = l.in;
    for (int k = 0; k < 5; ++k) {
      names.push_back("conv" + std::to_string(l.level) + "_" + std::to_string(k));
      s.push_back({names.back().c_str(), cin, growth[k], l.h, l.w, 1, 1, true});
      cin += growth[k];
    }
    names.push_back("predict_flow" + std::to_string(l.level));
    s.push_back({names.back().c_str(), cin, 2, l.h, l.w, 1, 1, false});
  }
  const struct { int in, out, dil; } context[] = {{565, 128, 1}, {128, 128, 2}, {128, 128, 4}, {128, 96, 8}, {96, 64, 16}, {64, 32, 1}, {32, 2, 1}};
  for (int k = 0; k < 7; ++k) {
    names.push_back("dc_conv" + std::to_string(k + 1));
    s.push_back({names.back().c_str(), context[k].in, context[k].out, 112, 160, 1, context[k].dil, k < 6});
  }
  return s;
}

// The VCN's spatial convolutions at the 576x768 segmentation input: levels 4, 3 and 2, cb
// channels over the 9x9 = 81 displacement images of the level's pixel grid.
std::vector<ConvShape> vcn_shapes() {
  return {{"vcn4.hw", 12, 12, 144, 192, 1, 1, false, 81}, {"vcn3.hw", 16, 16, 72, 96, 1, 1, false, 81},
          {"vcn2.hw", 16, 16, 36, 48, 1, 1, false, 81}};
}

struct Result {
  double macs = 0;
  bench::Stats device_ms;
};

// One layer recorded as a program of its own, ready to run. winograd_tile: 0 for the direct
// kernel, else the Winograd output tile (2, 4 or 6).
struct LayerProgram {
  std::unique_ptr<rt::Program> program;
  double macs = 0;
};

LayerProgram record_conv(rt::Context& ctx, const ConvShape& s, int winograd_tile) {
  std::mt19937 rng(1);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  LayerProgram l{std::make_unique<rt::Program>(ctx, s.name)};
  rt::Program& program = *l.program;
  const auto geometry = rt::ops::Conv2dGeometry::square(3, s.stride, s.dilation, s.dilation);
  std::vector<float> weight(size_t(s.cout) * s.cin * 9), bias(s.cout);
  for (float& v : weight) v = normal(rng) * 0.05f;
  for (float& v : bias) v = normal(rng) * 0.1f;
  auto w = rt::ops::conv2d_weights(program, s.name, weight, bias, s.cout, s.cin, geometry);
  rt::Tensor x = program.persistent({s.batch, s.cin, s.h, s.w}, "x");
  rt::Tensor y = program.persistent(rt::ops::conv2d_output_shape(x.shape(), w), "y");
  const rt::ops::Epilogue epilogue{s.leaky ? rt::ops::Activation::LeakyReLU : rt::ops::Activation::None, 0.1f};
  if (winograd_tile && rt::ops::winograd_applies(geometry)) {
    const int chunk = rt::ops::winograd_chunk_channels(s.h, s.w, s.cin, s.dilation, winograd_tile);
    auto ww = rt::ops::winograd_weights(program, s.name, weight, bias, s.cout, s.cin, chunk, s.dilation, winograd_tile);
    auto scratch = rt::ops::make_winograd_scratch(program, rt::ops::winograd_scratch_size(ww, s.h, s.w));
    rt::ops::conv2d_winograd(program, s.name, x, ww, y, scratch, epilogue);
  } else {
    rt::ops::conv2d(program, s.name, x, w, y, epilogue);
  }
  program.finalize(/*timestamps=*/true);
  std::vector<float> input(x.shape().numel());
  for (float& v : input) v = normal(rng);
  program.write(x, input);
  program.run();  // warm-up (first-touch of memory, JIT caches)
  l.macs = rt::ops::conv2d_macs(x.shape(), w);
  return l;
}

// Device milliseconds of one run per kind of dispatch: the part of its name after the layer's
// (winograd_in, winograd_gemm, winograd_out; the direct kernel is the layer's own name).
using KindTimes = std::map<std::string, double>;

std::string dispatch_kind(const std::string& dispatch, const std::string& layer) {
  if (dispatch.size() <= layer.size() + 1) return "conv2d";
  std::string kind = dispatch.substr(layer.size() + 1);
  while (!kind.empty() && std::isdigit(static_cast<unsigned char>(kind.back()))) kind.pop_back();  // chunk index
  return kind;
}

// One timed run: the sum of its dispatches' device times (wall time where the device has no
// timestamps), and where `kinds` is given, those times per kind of dispatch.
double timed_run(rt::Program& program, const std::string& layer = {}, KindTimes* kinds = nullptr) {
  const auto t0 = std::chrono::steady_clock::now();
  program.run();
  const auto timings = program.timings();
  double device = 0;
  for (const auto& t : timings) {
    device += t.ms;
    if (kinds) (*kinds)[dispatch_kind(t.name, layer)] += t.ms;
  }
  return !timings.empty() ? device : std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

Result time_conv(rt::Context& ctx, const ConvShape& s, int iterations, int winograd_tile) {
  LayerProgram l = record_conv(ctx, s, winograd_tile);
  std::vector<double> ms;
  for (int i = 0; i < iterations; ++i) ms.push_back(timed_run(*l.program));
  return {l.macs, bench::stats(ms)};
}

// One way to run a layer: the direct kernel (tile 0) or a Winograd tile, recorded with a tuning
// variable set where `env` is NAME=VALUE (rt::Tuning::apply; the program keeps what it recorded).
struct Variant {
  int tile = 0;
  std::string env;

  std::string name() const {
    const std::string kernel = tile ? "F(" + std::to_string(tile) + "x" + std::to_string(tile) + ")" : "direct";
    return env.empty() ? kernel : kernel + " with " + env;
  }
  LayerProgram record(rt::Context& ctx, const ConvShape& s) const {
    if (env.empty()) return record_conv(ctx, s, tile);
    const size_t eq = env.find('=');
    rt::ScopedTuning set(ctx, env.substr(0, eq), eq == std::string::npos ? "" : env.substr(eq + 1));
    return record_conv(ctx, s, tile);
  }
};

// Two variants of one layer in one process, run in turn
// iteration by iteration: on a shared machine, interference then hits both alike, so their
// ratio is steadier than that of two separate runs. Where a program sits in memory matters too:
// two copies of one variant, recorded one after the other, measured 0.94-0.97x apart. So each
// variant is recorded twice, once before and once after the other's copy, every turn runs all
// four (each variant first every other turn), and a variant's time is its two copies' mean.
struct PairResult {
  Result a, b;
  double paired_ratio = 0;  // the median over turns of B's time over A's
  std::map<std::string, double> a_kinds, b_kinds;  // median ms per kind of dispatch
};

// The median over turns of each kind's time.
std::map<std::string, double> kind_medians(const std::vector<KindTimes>& turns) {
  std::map<std::string, std::vector<double>> all;
  for (const auto& turn : turns)
    for (const auto& [kind, ms] : turn) all[kind].push_back(ms);
  std::map<std::string, double> medians;
  for (const auto& [kind, ms] : all) medians[kind] = bench::stats(ms).median;
  return medians;
}

PairResult time_pair(rt::Context& ctx, const ConvShape& s, int iterations, const Variant& a, const Variant& b) {
  LayerProgram a1 = a.record(ctx, s), b1 = b.record(ctx, s);
  LayerProgram b2 = b.record(ctx, s), a2 = a.record(ctx, s);
  std::vector<double> ma, mb, ratios;
  std::vector<KindTimes> ka, kb;
  for (int i = 0; i < iterations; ++i) {
    KindTimes kinds_a, kinds_b;
    auto run_a = [&](LayerProgram& l) { return timed_run(*l.program, s.name, &kinds_a); };
    auto run_b = [&](LayerProgram& l) { return timed_run(*l.program, s.name, &kinds_b); };
    double ta = 0, tb = 0;
    if (i % 2 == 0) {
      ta += run_a(a1), tb += run_b(b1);
      tb += run_b(b2), ta += run_a(a2);
    } else {
      tb += run_b(b2), ta += run_a(a2);
      ta += run_a(a1), tb += run_b(b1);
    }
    for (auto* k : {&kinds_a, &kinds_b})
      for (auto& [kind, ms] : *k) ms /= 2;
    ma.push_back(ta / 2);
    mb.push_back(tb / 2);
    ka.push_back(kinds_a);
    kb.push_back(kinds_b);
    ratios.push_back(tb / ta);
  }
  return {{a1.macs, bench::stats(ma)}, {b1.macs, bench::stats(mb)}, bench::stats(ratios).median, kind_medians(ka),
          kind_medians(kb)};
}

// --versus: each shape's two variants side by side, medians and minima, and B's time over A's.
void compare_variants(rt::Context& ctx, const std::vector<ConvShape>& shapes, int iterations, const Variant& a,
                      const Variant& b, const std::string& json_path) {
  const std::string na = a.name(), nb = b.name();
  std::printf("\nA: %s, B: %s, run in turn, %d iterations each\n", na.c_str(), nb.c_str(), iterations);
  std::printf("%-15s %9s %12s %12s %12s %12s %9s %9s %9s\n", "layer", "in HxW", "A ms (med)", "A ms (min)",
              "B ms (med)", "B ms (min)", "B/A med", "B/A min", "B/A pair");
  nlohmann::json out = {{"device", ctx.info().name}, {"driver", ctx.info().driver}, {"commit", bench::git_commit()},
                        {"huge_pages", ctx.info().host_pointer_import},
                        {"winograd_position_group", rt::ops::winograd_position_group(ctx)}, {"a", na}, {"b", nb},
                        {"layers", nlohmann::json::array()}};
  double total_a = 0, total_b = 0;
  for (const auto& s : shapes) {
    const PairResult r = time_pair(ctx, s, iterations, a, b);
    const Result &ra = r.a, &rb = r.b;
    char hw[32];
    std::snprintf(hw, sizeof hw, "%dx%d", s.h, s.w);
    std::printf("%-15s %9s %12.3f %12.3f %12.3f %12.3f %9.3f %9.3f %9.3f\n", s.name, hw, ra.device_ms.median,
                ra.device_ms.min, rb.device_ms.median, rb.device_ms.min, rb.device_ms.median / ra.device_ms.median,
                rb.device_ms.min / ra.device_ms.min, r.paired_ratio);
    for (const auto& [tag, kinds] : {std::pair{"A", &r.a_kinds}, std::pair{"B", &r.b_kinds}}) {
      std::printf("  %s:", tag);
      for (const auto& [kind, ms] : *kinds) std::printf(" %s %.3f", kind.c_str(), ms);
      std::printf("\n");
    }
    std::fflush(stdout);
    out["layers"].push_back({{"name", s.name}, {"a_ms_median", ra.device_ms.median}, {"a_ms_min", ra.device_ms.min},
                             {"a_kinds_ms", r.a_kinds}, {"b_kinds_ms", r.b_kinds},
                             {"b_ms_median", rb.device_ms.median}, {"b_ms_min", rb.device_ms.min},
                             {"paired_ratio", r.paired_ratio}});
    total_a += ra.device_ms.median;
    total_b += rb.device_ms.median;
  }
  std::printf("%-15s %9s %12.3f %12s %12.3f %12s %9.3f\n", "total", "", total_a, "", total_b, "", total_b / total_a);
  if (!json_path.empty()) std::ofstream(json_path) << out.dump(2) << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"conv2d throughput on the PWC-Net layer shapes at 448x640"};
  int threads = 0, iterations = 3;
  bool peers = false;
  int winograd_tile = 0, versus = -1;
  std::string versus_env;
  std::string json_path, only, peer_script = DYTANVO_BENCH_DIR "/peers/torch_conv2d.py",
                                  python = DYTANVO_PYTHON_PATH;
  app.add_option("--threads", threads, "CPU threads for lavapipe (LP_NUM_THREADS) and PyTorch; default: all cores");
  app.add_option("--iterations", iterations, "timed runs per shape")->check(CLI::PositiveNumber);
  app.add_flag("--peers", peers, "also time PyTorch CPU on the same shapes, same thread count");
  app.add_option("--winograd", winograd_tile,
                 "Winograd for the 3x3 stride-1 layers with this output tile: 2 for F(2x2,3x3), 4 for F(4x4,3x3), "
                 "6 for F(6x6,3x3) (MACs stay the direct count)")
      ->check(CLI::IsMember({2, 4, 6}));
  app.add_option("--versus", versus,
                 "compare with this variant in the same process, the two run in turn iteration by iteration: 0 "
                 "for the direct kernel, or a Winograd tile (2, 4, 6); the steadier comparison on a shared machine")
      ->check(CLI::IsMember({0, 2, 4, 6}))
      ->excludes("--peers");
  app.add_option("--versus-env", versus_env,
                 "compare like --versus, B recorded with this DYTANVO_ tuning variable set (NAME=VALUE, e.g. "
                 "DYTANVO_CONV_PIX=8); B takes --versus's tile if given, else A's")
      ->check([](const std::string& v) {
        return v.rfind("DYTANVO_", 0) == 0 && v.find('=') != std::string::npos && v.find('=') + 1 < v.size()
                   ? std::string()
                   : "expected DYTANVO_NAME=VALUE, not '" + v + "'";
      })
      ->excludes("--peers");
  std::string shape_set = "pwc";
  app.add_option("--shapes", shape_set,
                 "pwc: the matching network's layers at 448x640; vcn: the VCN's batched spatial convolutions at "
                 "576x768")
      ->check(CLI::IsMember({"pwc", "vcn"}))
      ->capture_default_str();
  app.add_option("--only", only, "run only shapes whose name contains this");
  app.add_option("--json", json_path, "write the results as JSON");
  app.add_option("--python", python, "Python interpreter with torch, for --peers");
  CLI11_PARSE(app, argc, argv);

  try {
    threads = bench::configure_lavapipe_threads(threads);
    rt::Context ctx({.verbose = false});
    std::string how;
    const double nominal = bench::nominal_cpu_peak_gflops(threads, &how);
    const int position_group = rt::ops::winograd_position_group(ctx);
    std::printf("device: %s (%s), driver %s\nthreads: %d   commit: %s%s   Winograd positions in sets of %d\n",
                ctx.info().name.c_str(), ctx.info().type.c_str(), ctx.info().driver.c_str(), threads,
                bench::git_commit().c_str(),
                ctx.info().host_pointer_import ? "   device buffers of 2 MiB and more in huge-page host memory" : "",
                position_group);
    // %peak is of the measured peak where there is one: the nominal figure assumes the base clock.
    const bench::CpuPeak measured = ctx.info().is_cpu() ? bench::measure_cpu_peak(threads) : bench::CpuPeak{};
    const double peak = measured.fma_gflops > 0 ? measured.fma_gflops : nominal;
    if (ctx.info().is_cpu()) {
      if (nominal > 0) std::printf("CPU nominal fp32 peak: %.0f GFLOP/s (%s)\n", nominal, how.c_str());
      if (measured.fma_gflops > 0)
        std::printf("CPU fp32 peak, measured: %.0f GFLOP/s on %d threads (%s); 8-lane multiply, then add (what "
                    "lavapipe emits): %.0f GFLOP/s\n",
                    measured.fma_gflops, threads, measured.fma_kind.c_str(), measured.mul_add8_gflops);
    }

    std::vector<ConvShape> shapes;
    for (const auto& s : shape_set == "vcn" ? vcn_shapes() : pwc_shapes())
      if (only.empty() || std::string(s.name).find(only) != std::string::npos) shapes.push_back(s);

    nlohmann::json peer_ms = nlohmann::json::object();
    if (peers) {
      nlohmann::json request = {{"threads", threads}, {"iterations", iterations}, {"shapes", nlohmann::json::array()}};
      for (const auto& s : shapes)
        request["shapes"].push_back({{"name", s.name}, {"cin", s.cin}, {"cout", s.cout}, {"h", s.h}, {"w", s.w},
                                     {"stride", s.stride}, {"dilation", s.dilation}, {"leaky", s.leaky}, {"batch", s.batch}});
      peer_ms = bench::run_json_command(python + " " + peer_script, request.dump());
    }

    if (versus >= 0 || !versus_env.empty()) {
      compare_variants(ctx, shapes, iterations, Variant{winograd_tile, ""},
                       Variant{versus >= 0 ? versus : winograd_tile, versus_env}, json_path);
      return 0;
    }
    std::printf("\n%-15s %5s %5s %9s %8s %10s %10s %8s", "layer", "cin", "cout", "in HxW", "GMAC", "ms (med)", "GFLOP/s",
                "%peak");
    if (peers) std::printf(" %10s %8s", "torch ms", "speedup");
    std::printf("\n");
    nlohmann::json out = {{"device", ctx.info().name}, {"driver", ctx.info().driver}, {"threads", threads},
                          {"commit", bench::git_commit()}, {"huge_pages", ctx.info().host_pointer_import},
                          {"winograd_position_group", position_group}, {"layers", nlohmann::json::array()}};
    if (nominal > 0) out["cpu_nominal_gflops"] = nominal;
    if (measured.fma_gflops > 0) out["cpu_peak_gflops"] = {{"fma", measured.fma_gflops}, {"fma_kind", measured.fma_kind},
                                                           {"mul_add_8_lanes", measured.mul_add8_gflops}};
    double total_ms = 0, total_macs = 0, total_peer = 0;
    for (const auto& s : shapes) {
      const Result r = time_conv(ctx, s, iterations, winograd_tile);
      const double gflops = 2 * r.macs / (r.device_ms.median * 1e6);
      char hw[32];
      std::snprintf(hw, sizeof hw, "%dx%d", s.h, s.w);
      std::printf("%-15s %5d %5d %9s %8.3f %10.3f %10.2f %7.1f%%", s.name, s.cin, s.cout, hw, r.macs * 1e-9,
                  r.device_ms.median, gflops, peak > 0 ? 100 * gflops / peak : 0.0);
      nlohmann::json row = {{"name", s.name}, {"macs", r.macs}, {"ms_median", r.device_ms.median},
                            {"ms_min", r.device_ms.min}, {"ms_max", r.device_ms.max}, {"gflops", gflops}};
      if (peers && peer_ms.contains(s.name)) {
        const double t = peer_ms[s.name].get<double>();
        std::printf(" %10.3f %7.2fx", t, t / r.device_ms.median);
        row["torch_ms"] = t;
        total_peer += t;
      }
      std::printf("\n");
      std::fflush(stdout);
      out["layers"].push_back(row);
      total_ms += r.device_ms.median;
      total_macs += r.macs;
    }
    std::printf("%-15s %5s %5s %9s %8.3f %10.3f %10.2f", "total", "", "", "", total_macs * 1e-9, total_ms,
                2 * total_macs / (total_ms * 1e6));
    if (peers && total_peer > 0) std::printf(" %18.3f %7.2fx", total_peer, total_peer / total_ms);
    std::printf("\n");
    out["total_ms"] = total_ms;
    if (peers) out["torch_total_ms"] = total_peer;
    if (!json_path.empty()) std::ofstream(json_path) << out.dump(2) << "\n";
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dytanvo-conv-bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
