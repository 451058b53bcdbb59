// `dytanvo run`: frames -> preprocessing -> device program (matching + pose passes) -> motions,
// trajectory, optional flow/mask files and evaluation. Motions are written as they are computed,
// so an error part-way keeps every result computed before it.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <opencv2/core.hpp>

#include "dytanvo/app/run_options.h"
#include "dytanvo/input/camera.h"
#include "dytanvo/input/cow_mask.h"
#include "dytanvo/eval/evaluation.h"
#include "dytanvo/output/flow_io.h"
#include "dytanvo/input/frames.h"
#include "dytanvo/eval/geometry.h"
#include "dytanvo/output/mask_io.h"
#include "dytanvo/odometry.h"
#include "dytanvo/eval/plot.h"
#include "dytanvo/eval/trajectory_io.h"

namespace dytanvo::app {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Weights {
  weights::WeightStore flow, pose;
};

Weights open_weights(const RunOptions& o) {
  if (!o.vo_weights.empty()) {
    if (!o.flow_weights.empty() || !o.pose_weights.empty())
      throw UsageError("--vo-weights replaces --flow-weights and --pose-weights; give one or the other");
    auto vo = weights::WeightStore::open(o.vo_weights);
    return {vo.prefixed("flowNet."), vo.prefixed("flowPoseNet.")};
  }
  if (o.flow_weights.empty() || o.pose_weights.empty())
    throw UsageError("weights: give --flow-weights FILE and --pose-weights FILE, or --vo-weights FILE");
  return {weights::WeightStore::open(o.flow_weights), weights::WeightStore::open(o.pose_weights)};
}

Intrinsics choose_intrinsics(const RunOptions& o) {
  if (!o.intrinsics.empty()) return parse_intrinsics_option(o.intrinsics);
  if (!o.kitti_calib.empty()) return read_kitti_calibration(o.kitti_calib);
  return dataset_intrinsics(o.dataset, path_says_15mm(o.images));
}

bool kitti_geometry(const RunOptions& o) { return o.dataset == "kitti" || !o.kitti_calib.empty(); }

std::vector<float> to_planes(const cv::Mat& hwc) {
  std::vector<float> planes(size_t(hwc.total()) * hwc.channels());
  hwc_to_chw(hwc, planes.data());
  return planes;
}

std::vector<float> network_frame(const cv::Mat& bgr, const FrameGeometry& geometry) {
  const cv::Mat net = apply_geometry(bgr, geometry);
  std::vector<float> planes(size_t(3) * net.total());
  bgr_to_network_planes(net, planes.data());
  return planes;
}

// Per-stage wall and device times over the run, for --profile.
class Profile {
 public:
  void add(const std::string& stage, double ms) {
    auto& v = stages_[stage];
    if (v.empty()) order_.push_back(stage);
    v.push_back(ms);
  }
  // One pair's device time per dispatch. The table shows medians over the pairs: the first pair's
  // times include one-time costs (lavapipe compiles a shader variant on its first dispatch), which
  // a sum over a short run would charge to whichever dispatches came first.
  void add_pair_dispatches(const std::vector<rt::DispatchTiming>& times) {
    std::map<std::string, double> pair;
    std::map<std::string, std::pair<double, size_t>> per_shader;  // ms and dispatches
    for (const auto& d : times) {
      pair[d.name] += d.ms;
      auto& [ms, count] = per_shader[d.shader];
      ms += d.ms, ++count;
    }
    for (const auto& [name, ms] : pair) dispatch_ms_[name].push_back(ms);
    for (const auto& [shader, totals] : per_shader) {
      shader_ms_[shader].push_back(totals.first);
      shader_dispatches_[shader] = totals.second;
    }
  }
  // The same medians summed per kernel variant: where a pair's time goes by kind of work.
  void print_shaders() const {
    double total = 0;
    const auto rows = by_median(shader_ms_, total);
    std::fprintf(stderr, "\n%-40s %12s %7s %11s   (median device time per frame pair)\n", "shader", "ms", "share",
                 "dispatches");
    for (const auto& [ms, shader] : rows)
      std::fprintf(stderr, "%-40s %12.1f %6.1f%% %11zu\n", shader.c_str(), ms, 100 * ms / total,
                   shader_dispatches_.at(shader));
  }
  void print_top_dispatches(size_t count) const {
    double total = 0;
    const auto rows = by_median(dispatch_ms_, total);
    std::fprintf(stderr, "\n%-40s %12s %7s   (median device time per frame pair)\n", "dispatch", "ms", "share");
    for (size_t i = 0; i < std::min(count, rows.size()); ++i)
      std::fprintf(stderr, "%-40s %12.1f %6.1f%%\n", rows[i].second.c_str(), rows[i].first, 100 * rows[i].first / total);
  }

  void print() const {
    std::fprintf(stderr, "\n%-28s %10s %10s %10s %6s\n", "stage", "median ms", "min ms", "max ms", "n");
    for (const auto& name : order_) {
      const auto& v = stages_.at(name);
      std::fprintf(stderr, "%-28s %10.2f %10.2f %10.2f %6zu\n", name.c_str(), median(v),
                   *std::min_element(v.begin(), v.end()), *std::max_element(v.begin(), v.end()), v.size());
    }
  }

 private:
  static double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  }
  // (median, name) of each entry, costliest first; `total` gets the medians' sum.
  static std::vector<std::pair<double, std::string>> by_median(const std::map<std::string, std::vector<double>>& times,
                                                               double& total) {
    std::vector<std::pair<double, std::string>> rows;
    total = 0;
    for (const auto& [name, v] : times) {
      rows.push_back({median(v), name});
      total += rows.back().first;
    }
    std::sort(rows.rbegin(), rows.rend());
    return rows;
  }
  std::map<std::string, std::vector<double>> dispatch_ms_;
  std::map<std::string, std::vector<double>> shader_ms_;
  std::map<std::string, size_t> shader_dispatches_;  // per pair
  std::map<std::string, std::vector<double>> stages_;
  std::vector<std::string> order_;
};

class Progress {
 public:
  Progress(bool enabled, std::optional<size_t> total) : enabled_(enabled && isatty(STDERR_FILENO)), total_(total) {}
  void update(size_t pairs_done) {
    if (!enabled_) return;
    const double s = ms_since(start_) / 1000.0, fps = s > 0 ? pairs_done / s : 0;
    std::fprintf(stderr, "\r%zu", pairs_done);
    if (total_ && *total_ > 1) {
      const double eta = fps > 0 ? (double(*total_ - 1) - pairs_done) / fps : 0;
      std::fprintf(stderr, "/%zu pairs  %.2f pairs/s  ETA %.0f s   ", *total_ - 1, fps, eta);
    } else {
      std::fprintf(stderr, " pairs  %.2f pairs/s   ", fps);
    }
    std::fflush(stderr);
  }
  void finish() {
    if (enabled_) std::fprintf(stderr, "\n");
  }

 private:
  bool enabled_;
  std::optional<size_t> total_;
  Clock::time_point start_ = Clock::now();
};

struct Outputs {
  fs::path dir;
  std::ofstream motions;
  bool flow = false, mask = false;
};

Outputs open_outputs(const RunOptions& o) {
  Outputs out;
  out.dir = o.out;
  std::error_code ec;
  fs::create_directories(out.dir, ec);
  if (ec) throw UsageError("--out " + o.out + ": cannot create the folder: " + ec.message());
  if (o.save_flow) fs::create_directories(out.dir / "flow");
  if (o.save_mask) fs::create_directories(out.dir / "mask");
  out.flow = o.save_flow;
  out.mask = o.save_mask;
  out.motions.open(out.dir / "motions.txt", std::ios::trunc);
  if (!out.motions) throw UsageError("--out " + o.out + ": cannot write motions.txt");
  return out;
}

void write_motion_line(std::ofstream& out, const std::vector<float>& m) {
  char line[256];
  std::snprintf(line, sizeof line, "%.9g %.9g %.9g %.9g %.9g %.9g\n", m[0], m[1], m[2], m[3], m[4], m[5]);
  out << line;
  out.flush();  // a later failure must not lose this pair
}

void save_pair_files(const Outputs& out, size_t pair, const PairResult& r, const cv::Mat& mask, int h, int w) {
  const std::string stem = flow_file_stem(pair);
  if (out.flow) {
    const cv::Mat flow = flow_from_network_planes(r.flow.data(), h, w);
    write_flow_npy((out.dir / "flow" / (stem + ".npy")).string(), flow);
    write_flow_png((out.dir / "flow" / (stem + ".png")).string(), flow);
  }
  if (out.mask) write_mask_png((out.dir / "mask" / (stem + ".png")).string(), mask);
}

void write_trajectories(const fs::path& dir, const std::vector<Motion>& motions) {
  const auto poses = compose_trajectory(motions);
  write_tartan_air_poses(dir / "trajectory.txt", poses);
  write_tum_poses(dir / "trajectory_tum.txt", poses);
}

void evaluate(const RunOptions& o, const fs::path& dir, const std::vector<Motion>& motions) {
  const GroundTruth gt = read_ground_truth(o.gt, parse_gt_format(o.gt_format));
  if (gt.poses.size() != motions.size() + 1)
    throw UsageError("--gt " + o.gt + ": has " + std::to_string(gt.poses.size()) + " poses, but the run has " +
                     std::to_string(motions.size() + 1) + " frames");
  EvaluationOptions options;
  options.kitti_lengths = kitti_geometry(o);
  const MotionEvaluation ev = evaluate_motions(gt.poses, motions, options);
  write_metrics_json(dir / "metrics.json", ev.result);
  write_tartan_air_poses(dir / "trajectory_aligned.txt", ev.result.ate.est_aligned);
  write_trajectory_plot(dir / "trajectory.png", gt.poses, ev.result.ate.est_aligned, {.title = ate_title(ev.result.ate.ate)});
  std::printf("ATE %.6f  RPE rot %.6f trans %.6f  KITTI t_err %.6f r_err %.6f\n", ev.result.ate.ate,
              ev.result.rpe.rotation, ev.result.rpe.translation, ev.result.kitti.translation_ratio,
              ev.result.kitti.rotation_deg_per_m);
}

int run_sequence(const RunOptions& o) {
  const NetworkSize size = parse_size_option(o.size);
  if (o.iterations > 1 && o.seg_weights.empty())
    throw UsageError("--iterations " + std::to_string(o.iterations) + " needs --seg-weights and --midas-weights");
  Weights w = open_weights(o);
  const Intrinsics intrinsics = choose_intrinsics(o);
  FrameSource frames = FrameSource::open(o.images);
  Frame frame;
  if (!frames.next(frame)) throw UsageError("--images " + o.images + ": no frames");
  const FrameGeometry geometry = plan_geometry(frame.bgr.size(), size, kitti_geometry(o));

  rt::ContextOptions co;
  co.device = o.device;
  co.verbose = o.verbose;
  rt::Context ctx(co);
  OdometryConfig config;
  config.height = size.height;
  config.width = size.width;
  config.iterations = o.iterations;
  config.seg_thresh = o.seg_thresh;
  config.profile = o.profile;
  config.keep_flow = o.save_flow;
  config.fp16 = o.fp16;
  Odometry vo(ctx, w.flow, w.pose, config);
  if (o.verbose)
    std::fprintf(stderr,
                 "dytanvo: arena %.1f MiB, scratch %.1f MiB, weights %.1f MiB, %.2f GMAC matching + %.2f GMAC per pose pass\n",
                 vo.arena_bytes() / 1048576.0, vo.scratch_bytes() / 1048576.0, vo.weight_bytes() / 1048576.0, vo.matcher_macs() * 1e-9,
                 vo.pose_macs() * 1e-9);
  vo.set_intrinsics(to_planes(network_intrinsics_layer(intrinsics, geometry)));

  Outputs out = open_outputs(o);
  const int h = vo.flow_height(), wd = vo.flow_width();
  LegacyRandomState rng(o.seed);
  Profile profile;
  Progress progress(!o.quiet, frames.frame_count());
  std::vector<Motion> motions;
  auto t0 = Clock::now();
  vo.begin(network_frame(frame.bgr, geometry));
  profile.add("first frame (host + device)", ms_since(t0));
  int status = 0;
  try {
    while ((o.max_frames == 0 || motions.size() + 1 < size_t(o.max_frames)) && frames.next(frame)) {
      t0 = Clock::now();
      const auto input = network_frame(frame.bgr, geometry);
      const cv::Mat mask = o.init_mask == "cow" ? cow_mask(h, wd, rng) : cv::Mat::zeros(h, wd, CV_32F);
      const std::vector<float> mask_plane(mask.ptr<float>(), mask.ptr<float>() + size_t(h) * wd);
      profile.add("host: decode + preprocess", ms_since(t0));
      t0 = Clock::now();
      const PairResult r = vo.step(input, mask_plane);
      profile.add("device pair (wall)", ms_since(t0));
      for (const auto& s : vo.stage_times()) profile.add("device: " + s.name, s.ms);
      profile.add_pair_dispatches(vo.dispatch_times());
      motions.push_back(Motion(Eigen::Map<const Eigen::Matrix<float, 6, 1>>(r.motion.data())));
      write_motion_line(out.motions, r.motion);
      save_pair_files(out, motions.size() - 1, r, mask, h, wd);
      progress.update(motions.size());
    }
  } catch (const std::exception& e) {
    progress.finish();
    std::fprintf(stderr, "dytanvo: stopped after frame %zu (%s): %s\n", frame.index, frame.name.c_str(), e.what());
    std::fprintf(stderr, "dytanvo: the %zu motions computed before it are in %s\n", motions.size(),
                 (out.dir / "motions.txt").c_str());
    status = 1;
  }
  progress.finish();
  write_trajectories(out.dir, motions);
  if (status == 0 && !o.gt.empty()) evaluate(o, out.dir, motions);
  if (o.profile) {
    profile.print();
    profile.print_top_dispatches(25);
    profile.print_shaders();
  }
  if (!o.quiet) std::fprintf(stderr, "dytanvo: %zu frame pairs, results in %s\n", motions.size(), out.dir.c_str());
  return status;
}

}  // namespace

int run(const RunOptions& options) {
  try {
    return run_sequence(options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dytanvo: %s\n", e.what());
    return dynamic_cast<const UsageError*>(&e) ? 2 : 1;
  }
}

}  // namespace dytanvo::app
