// `dytanvo run`: frames -> preprocessing -> device program (matching + pose passes) -> motions,
// trajectory, optional flow/mask files and evaluation. Motions are written as they are computed,
// so an error part-way keeps every result computed before it. The files it writes:
// run_outputs.h; --profile's tables: run_profile.h; the progress line: progress.h.
#include <csignal>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>

#include <opencv2/core.hpp>

#include "dytanvo/app/progress.h"
#include "dytanvo/app/run_options.h"
#include "dytanvo/app/run_outputs.h"
#include "dytanvo/app/run_profile.h"
#include "dytanvo/depth.h"
#include "dytanvo/vcn.h"
#include "dytanvo/eval/evaluation.h"
#include "dytanvo/eval/geometry.h"
#include "dytanvo/eval/plot.h"
#include "dytanvo/eval/trajectory_io.h"
#include "dytanvo/input/camera.h"
#include "dytanvo/input/cow_mask.h"
#include "dytanvo/input/frames.h"
#include "dytanvo/odometry.h"
#include "dytanvo/output/flow_io.h"
#include "dytanvo/output/mask_io.h"
#include "dytanvo/segnet_stage.h"

namespace dytanvo::app {
namespace {

namespace fs = std::filesystem;

// SIGINT / SIGTERM during a run: the handler only records the signal; the loop stops before the
// next pair, so the pair being computed and its files are finished, and the trajectories (and
// metrics against the ground truth's prefix) of the pairs so far are written.
volatile std::sig_atomic_t g_stop_signal = 0;

extern "C" void record_stop_signal(int signal) { g_stop_signal = signal; }

class StopSignals {
 public:
  StopSignals() {
    g_stop_signal = 0;
    struct sigaction sa {};
    sa.sa_handler = record_stop_signal;
    sa.sa_flags = SA_RESETHAND;  // a second Ctrl-C ends the process at once
    sigemptyset(&sa.sa_mask);
    for (int s : {SIGINT, SIGTERM}) sigaction(s, &sa, &previous_[s == SIGINT ? 0 : 1]);
  }
  ~StopSignals() {
    sigaction(SIGINT, &previous_[0], nullptr);
    sigaction(SIGTERM, &previous_[1], nullptr);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  static int received() { return g_stop_signal; }

 private:
  struct sigaction previous_[2] {};
};

const char* signal_name(int s) { return s == SIGINT ? "SIGINT" : s == SIGTERM ? "SIGTERM" : "a signal"; }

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

// The camera must fit the frame, in the precision the networks use it in: focal lengths finite and
// positive as floats, the principal point inside the raw frame (a calibration of another size, or
// a preset for another camera, is caught here rather than as a wrong trajectory).
void check_intrinsics_fit(const Intrinsics& k, cv::Size raw) {
  const float fx = float(k.fx), fy = float(k.fy);
  char what[160];
  std::snprintf(what, sizeof what, "intrinsics fx=%g fy=%g cx=%g cy=%g", k.fx, k.fy, k.cx, k.cy);
  if (!std::isfinite(fx) || !std::isfinite(fy) || fx <= 0 || fy <= 0)
    throw UsageError(std::string(what) + ": focal lengths must be finite and > 0 in float32");
  if (!(k.cx >= 0 && k.cx <= raw.width && k.cy >= 0 && k.cy <= raw.height))
    throw UsageError(std::string(what) + ": the principal point is outside the " + std::to_string(raw.width) + "x" +
                     std::to_string(raw.height) + " frame (are they for another image size?)");
}

// --gt read before any device work, its pose count checked against the frames where known.
std::optional<GroundTruth> read_gt_up_front(const RunOptions& o, std::optional<size_t> frame_count) {
  if (o.gt.empty()) return std::nullopt;
  GroundTruth gt = read_ground_truth(o.gt, parse_gt_format(o.gt_format));
  size_t frames = frame_count.value_or(0);
  if (frames && o.max_frames > 0) frames = std::min(frames, size_t(o.max_frames));
  // With --max-frames the run evaluates against the ground truth's first poses.
  const bool fits = o.max_frames > 0 ? gt.poses.size() >= frames : gt.poses.size() == frames;
  if (frames && !fits)
    throw UsageError("--gt " + o.gt + ": has " + std::to_string(gt.poses.size()) + " poses, but the run has " +
                     std::to_string(frames) + " frames");
  return gt;
}

// Against the ground truth's first motions.size() + 1 poses when the run was `interrupted` or
// stopped by --max-frames.
void evaluate(const RunOptions& o, GroundTruth gt, const fs::path& dir, const std::vector<Motion>& motions,
              bool interrupted = false) {
  if ((interrupted || o.max_frames > 0) && gt.poses.size() > motions.size() + 1) {
    gt.poses.resize(motions.size() + 1);
    if (gt.timestamps.size() > gt.poses.size()) gt.timestamps.resize(gt.poses.size());
  }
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

// The options' combinations, checked before anything is opened; returns the pose passes per pair.
int check_option_combinations(const RunOptions& o) {
  const bool loop_weights = !o.seg_weights.empty() && !o.midas_weights.empty();
  const int iterations = o.iterations > 0 ? o.iterations : loop_weights ? 2 : 1;
  if (iterations > 1 && !loop_weights) {
    std::string missing = o.seg_weights.empty() ? "--seg-weights" : "";
    if (o.midas_weights.empty()) missing += std::string(missing.empty() ? "" : " and ") + "--midas-weights";
    throw UsageError("--iterations " + std::to_string(iterations) + " runs the motion segmentation network between "
                     "the pose passes; it needs " + missing + " FILE");
  }
  if (iterations > 1 && o.fp16)
    throw UsageError("--fp16 with --iterations " + std::to_string(iterations) + ": the segmentation loop runs in fp32 "
                     "only (fp16 cost volumes move the flow by tenths of a pixel); drop --fp16");
  if (o.stop_eps > 0 && iterations == 1) throw UsageError("--stop-eps needs more than one pass (--iterations N > 1)");
  if (o.save_depth && o.midas_weights.empty()) throw UsageError("--save-depth needs --midas-weights FILE");
  if (o.intrinsics_given && o.intrinsics.empty()) throw UsageError("--intrinsics is empty; expected fx,fy,cx,cy");
  if (o.gt_format_given && o.gt.empty()) throw UsageError("--gt-format " + o.gt_format + " is given without --gt FILE");
  if (o.save_vcn && o.seg_weights.empty()) throw UsageError("--save-vcn needs --seg-weights FILE");
  if (!o.seg_variant.empty() && o.seg_weights.empty())
    throw UsageError("--seg-variant " + o.seg_variant + " is given without --seg-weights FILE");
  if (!o.seg_weights.empty() && iterations == 1 && !o.save_vcn)
    std::fprintf(stderr, "dytanvo: warning: --seg-weights is unused at --iterations 1 without --save-vcn (one pose pass, "
                         "no segmentation)\n");
  if (!o.midas_weights.empty() && !o.save_depth && iterations == 1)
    std::fprintf(stderr, "dytanvo: warning: --midas-weights is unused at --iterations 1 without --save-depth\n");
  return iterations;
}

manifests::SegnetVariant segnet_variant(const RunOptions& o) {
  if (o.seg_variant.empty()) return segnet_variant_from_name(o.seg_weights);
  return o.seg_variant == "kitti" ? manifests::SegnetVariant::Kitti : manifests::SegnetVariant::SceneFlow;
}

// --save-mask with segmentation: every segmentation pass's probabilities, the final binary mask
// and the overlay, at the raw size.
void save_segmentation_masks(const Outputs& out, size_t pair, const SegNetStage& seg, const PairResult& r,
                             const std::vector<float>& thresholds, const cv::Mat& frame_t) {
  const std::string stem = flow_file_stem(pair);
  const cv::Size raw = frame_t.size();
  std::vector<float> probs;
  for (int k = 0; k + 1 < r.passes(); ++k) {
    probs = seg.probabilities(k);
    write_npy_float32((out.dir / "mask" / (stem + "_iter" + std::to_string(k + 1) + "_prob.npy")).string(),
                      probs.data(), {raw.height, raw.width});
  }
  if (probs.empty()) return;
  const cv::Mat binary = binary_mask_from_probabilities(probs.data(), raw, thresholds[r.passes() - 2]);
  write_mask_png((out.dir / "mask" / (stem + ".png")).string(), binary);
  write_mask_overlay_png((out.dir / "mask" / (stem + "_overlay.png")).string(), frame_t, binary);
}

int run_sequence(const RunOptions& o) {
  const NetworkSize size = parse_size_option(o.size);
  const int iterations = check_option_combinations(o);
  const bool loop = iterations > 1;
  std::optional<weights::WeightStore> midas_weights, seg_weights;
  if (o.save_depth || loop) midas_weights = weights::WeightStore::open(o.midas_weights);
  if (o.save_vcn || loop) seg_weights = weights::WeightStore::open(o.seg_weights);
  Weights w = open_weights(o);
  const Intrinsics intrinsics = choose_intrinsics(o);
  FrameSource frames = FrameSource::open(o.images);
  if (!frames.case_skipped().empty())
    std::fprintf(stderr, "dytanvo: warning: %zu file(s) in --images %s skipped for an upper-case extension (as the "
                         "reference skips them), e.g. '%s'\n", frames.case_skipped().size(), o.images.c_str(),
                 frames.case_skipped()[0].c_str());
  Frame frame;
  if (!frames.next(frame)) throw UsageError("--images " + o.images + ": no frames");
  const FrameGeometry geometry = plan_geometry(frame.bgr.size(), size, kitti_geometry(o));
  check_intrinsics_fit(intrinsics, frame.bgr.size());
  const std::optional<GroundTruth> gt = read_gt_up_front(o, frames.frame_count());
  const FrameTimes times = FrameTimes::choose(o, frames);
  Outputs out = open_outputs(o);  // created and writable before any device work

  rt::ContextOptions co;
  co.device = o.device;
  co.verbose = o.verbose;
  rt::Context ctx(co);
  OdometryConfig config;
  config.height = size.height;
  config.width = size.width;
  config.iterations = iterations;
  config.stop_eps = o.stop_eps;
  config.seg_thresh = o.seg_thresh;
  config.profile = o.profile;
  config.keep_flow = o.save_flow;
  config.fp16 = o.fp16;
  std::unique_ptr<SegNetStage> stage;
  if (loop) stage = std::make_unique<SegNetStage>(*seg_weights, *midas_weights,
                                                  SegNetStage::Config{geometry, intrinsics, segnet_variant(o)});
  SegNetStage* seg = stage.get();
  Odometry vo(ctx, w.flow, w.pose, config, std::move(stage));
  const std::vector<float> thresholds = threshold_schedule(o.seg_thresh, iterations);
  // Without the loop, --save-depth and --save-vcn run MiDaS and the VCN on their own.
  std::optional<DepthEstimator> depth;
  if (midas_weights && !loop) depth.emplace(ctx, *midas_weights, frame.bgr.size(), o.fp16);
  std::optional<VcnEstimator> vcn;
  if (seg_weights && !loop) vcn.emplace(ctx, *seg_weights, segnet_variant(o), frame.bgr.size());
  if (seg && o.verbose)
    std::fprintf(stderr, "dytanvo: segmentation at %dx%d: %.2f GMAC VCN + %.2f GMAC MiDaS per pair, %.2f GMAC head per "
                         "pass\n", seg->segnet_size().height, seg->segnet_size().width, seg->vcn_macs() * 1e-9,
                 seg->midas_macs() * 1e-9, seg->head_macs() * 1e-9);
  if (vcn && o.verbose)
    std::fprintf(stderr, "dytanvo: VCN at %dx%d: weights %.1f MiB, arena %.1f MiB, %.2f GMAC per pair\n", vcn->size().height,
                 vcn->size().width, vcn->weight_bytes() / 1048576.0, vcn->arena_bytes() / 1048576.0, vcn->macs() * 1e-9);
  if (depth && o.verbose)
    std::fprintf(stderr, "dytanvo: MiDaS at %dx%d: weights %.1f MiB, arena %.1f MiB, %.2f GMAC per frame\n", depth->height(),
                 depth->width(), depth->weight_bytes() / 1048576.0, depth->arena_bytes() / 1048576.0, depth->macs() * 1e-9);
  if (o.verbose)
    std::fprintf(stderr,
                 "dytanvo: arena %.1f MiB, scratch %.1f MiB, weights %.1f MiB, %.2f GMAC matching + %.2f GMAC per pose pass\n",
                 vo.arena_bytes() / 1048576.0, vo.scratch_bytes() / 1048576.0, vo.weight_bytes() / 1048576.0, vo.matcher_macs() * 1e-9,
                 vo.pose_macs() * 1e-9);
  vo.set_intrinsics(to_planes(network_intrinsics_layer(intrinsics, geometry)));

  const int h = vo.flow_height(), wd = vo.flow_width();
  LegacyRandomState rng(o.seed);
  RunProfile profile;
  Progress progress(!o.quiet, frames.frame_count());
  std::vector<Motion> motions;
  auto t0 = Clock::now();
  vo.begin(network_frame(frame.bgr, geometry));
  cv::Mat frame_t = frame.bgr;  // the first frame of the next pair
  profile.add("first frame (host + device)", ms_since(t0));
  int status = 0;
  const StopSignals stop_signals;
  try {
    while ((o.max_frames == 0 || motions.size() + 1 < size_t(o.max_frames)) && !StopSignals::received() &&
           frames.next(frame)) {
      t0 = Clock::now();
      const auto input = network_frame(frame.bgr, geometry);
      const cv::Mat mask = o.init_mask == "cow" ? cow_mask(h, wd, rng) : cv::Mat::zeros(h, wd, CV_32F);
      const std::vector<float> mask_plane(mask.ptr<float>(), mask.ptr<float>() + size_t(h) * wd);
      profile.add("host: decode + preprocess", ms_since(t0));
      if (seg) seg->set_frames(frame_t, frame.bgr);
      t0 = Clock::now();
      const PairResult r = vo.step(input, mask_plane);
      profile.add("device pair (wall)", ms_since(t0));
      for (const auto& s : vo.stage_times()) profile.add("device: " + s.name, s.ms);
      profile.add_pair_dispatches(vo.dispatch_times());
      for (float v : r.motion)
        if (!std::isfinite(v))
          throw std::runtime_error("pair " + std::to_string(motions.size()) + " gave a non-finite motion (NaN or Inf); "
                                   "not written");
      motions.push_back(Motion(Eigen::Map<const Eigen::Matrix<float, 6, 1>>(r.motion.data())));
      write_motion_line(out.motions, r.motion);
      const size_t pair = motions.size() - 1;
      save_pair_files(out, pair, r, mask, h, wd, /*mask_png=*/!seg);
      if (seg && o.save_mask) save_segmentation_masks(out, pair, *seg, r, thresholds, frame_t);
      if (seg && o.save_vcn) save_vcn_file(out, pair, seg->vcn_result(), seg->segnet_size());
      if (seg && o.save_depth) save_depth_files(out, pair, seg->depth(), kMidasHeight, seg->depth_width());
      if (out.passes) write_passes_line(*out.passes, r.passes());
      if (vcn) {
        t0 = Clock::now();
        vcn->run(frame_t, frame.bgr);
        save_vcn_file(out, motions.size() - 1, vcn->read(), vcn->size());
        profile.add("VCN (device + write)", ms_since(t0));
      }
      if (depth) {
        t0 = Clock::now();
        save_depth_files(out, motions.size() - 1, depth->estimate(frame_t), depth->height(), depth->width());
        profile.add("depth (MiDaS, device + write)", ms_since(t0));
      }
      frame_t = frame.bgr;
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
  const int stopped_by = StopSignals::received();
  if (motions.empty() && status == 0 && !stopped_by) {
    std::fprintf(stderr, "dytanvo: --images %s: one frame (or --max-frames 1), so no frame pair to estimate a motion "
                         "from\n", o.images.c_str());
    status = 1;
  }
  if (stopped_by && status == 0) {
    std::fprintf(stderr, "dytanvo: interrupted by %s after %zu frame pairs; their motions, trajectories%s are in %s\n",
                 signal_name(stopped_by), motions.size(), o.gt.empty() ? "" : " and metrics", out.dir.c_str());
    status = 128 + stopped_by;
  }
  write_trajectories(out.dir, motions, times, o.camera_frame);
  if ((status == 0 || stopped_by) && gt && !motions.empty()) evaluate(o, *gt, out.dir, motions, stopped_by != 0);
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
