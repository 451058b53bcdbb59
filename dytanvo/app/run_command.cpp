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
#include "dytanvo/api/tracker_internals.h"
#include "dytanvo/vcn.h"
#include "dytanvo/eval/evaluation.h"
#include "dytanvo/eval/geometry.h"
#include "dytanvo/eval/plot.h"
#include "dytanvo/eval/trajectory_io.h"
#include "dytanvo/input/camera.h"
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

bool kitti_geometry(const RunOptions& o) { return o.dataset == "kitti" || !o.kitti_calib.empty(); }

// The library's configuration from the options; the intrinsics resolved as the reference does.
Config tracker_config(const RunOptions& o) {
  Config c;
  c.vo_weights = o.vo_weights;
  c.flow_weights = o.flow_weights;
  c.pose_weights = o.pose_weights;
  c.seg_weights = o.seg_weights;
  c.midas_weights = o.midas_weights;
  c.seg_variant = o.seg_variant;
  const NetworkSize size = parse_size_option(o.size);
  c.height = size.height;
  c.width = size.width;
  c.kitti_geometry = kitti_geometry(o);
  c.iterations = o.iterations;
  c.stop_eps = o.stop_eps;
  c.seg_thresh = o.seg_thresh;
  c.cow_initial_mask = o.init_mask == "cow";
  c.seed = o.seed;
  c.fp16 = o.fp16;
  c.device = o.device;
  c.verbose = o.verbose;
  c.want_flow = o.save_flow;
  c.want_mask = o.save_mask;
  c.want_depth = o.save_depth;
  return c;
}

Intrinsics choose_intrinsics(const RunOptions& o) {
  if (!o.intrinsics.empty()) return parse_intrinsics_option(o.intrinsics);
  if (!o.kitti_calib.empty()) return read_kitti_calibration(o.kitti_calib);
  return dataset_intrinsics(o.dataset, path_says_15mm(o.images));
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
              bool stopped_early = false) {
  if ((stopped_early || o.max_frames > 0) && gt.poses.size() > motions.size() + 1) {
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

// The options' combinations, checked before anything is opened (the library checks the rest);
// returns the pose passes per pair.
// A folder given to an option that takes a file is a mistake in the command line (exit 2).
void refuse_folder(const char* option, const std::string& path, const char* expected) {
  std::error_code ec;
  if (!path.empty() && fs::is_directory(path, ec))
    throw UsageError(std::string(option) + " " + path + " is a folder; expected " + expected);
}

int check_option_combinations(const RunOptions& o, const Config& config) {
  const int iterations = resolve_iterations(config);
  refuse_folder("--gt", o.gt, "a text file of poses (tx ty tz qx qy qz qw per line, or --gt-format)");
  refuse_folder("--kitti-calib", o.kitti_calib, "a KITTI calib.txt file");
  refuse_folder("--timestamps", o.timestamps, "a text file of one time per frame");
  if (o.intrinsics_given && o.intrinsics.empty()) throw UsageError("--intrinsics is empty; expected fx,fy,cx,cy");
  if (o.gt_format_given && o.gt.empty()) throw UsageError("--gt-format " + o.gt_format + " is given without --gt FILE");
  if (o.save_vcn && o.seg_weights.empty()) throw UsageError("--save-vcn needs --seg-weights FILE");
  if (!o.seg_weights.empty() && iterations == 1 && !o.save_vcn)
    std::fprintf(stderr, "dytanvo: warning: --seg-weights is unused at --iterations 1 without --save-vcn (one pose pass, "
                         "no segmentation)\n");
  if (!o.midas_weights.empty() && !o.save_depth && iterations == 1)
    std::fprintf(stderr, "dytanvo: warning: --midas-weights is unused at --iterations 1 without --save-depth\n");
  return iterations;
}

cv::Mat mat_of(const Array& a) {
  return cv::Mat(int(a.shape[0]), int(a.shape[1]), CV_32FC(a.shape.size() > 2 ? int(a.shape[2]) : 1),
                 const_cast<float*>(a.data.data()));
}

// --save-mask with segmentation: every segmentation pass's probabilities, the final binary mask
// and the overlay, at the raw size.
void save_segmentation_masks(const Outputs& out, size_t pair, const TrackResult& r, const cv::Mat& frame_t) {
  const std::string stem = flow_file_stem(pair);
  const auto& probs = r.mask_probabilities;
  for (int64_t k = 0; k < probs.shape[0]; ++k)
    write_npy_float32((out.dir / "mask" / (stem + "_iter" + std::to_string(k + 1) + "_prob.npy")).string(),
                      probs.data.data() + k * probs.shape[1] * probs.shape[2], {probs.shape[1], probs.shape[2]});
  write_mask_png((out.dir / "mask" / (stem + ".png")).string(), mat_of(r.mask));
  write_mask_overlay_png((out.dir / "mask" / (stem + "_overlay.png")).string(), frame_t, mat_of(r.mask));
}

void print_memory_plan(Tracker& tracker, const std::optional<VcnEstimator>& vcn) {
  Odometry& vo = TrackerInternals::odometry(tracker);
  if (const SegNetStage* seg = TrackerInternals::segmentation(tracker))
    std::fprintf(stderr, "dytanvo: segmentation at %dx%d: %.2f GMAC VCN + %.2f GMAC MiDaS per pair, %.2f GMAC head per "
                         "pass\n", seg->segnet_size().height, seg->segnet_size().width, seg->vcn_macs() * 1e-9,
                 seg->midas_macs() * 1e-9, seg->head_macs() * 1e-9);
  if (vcn)
    std::fprintf(stderr, "dytanvo: VCN at %dx%d: weights %.1f MiB, arena %.1f MiB, %.2f GMAC per pair\n", vcn->size().height,
                 vcn->size().width, vcn->weight_bytes() / 1048576.0, vcn->arena_bytes() / 1048576.0, vcn->macs() * 1e-9);
  if (const DepthEstimator* depth = TrackerInternals::depth(tracker))
    std::fprintf(stderr, "dytanvo: MiDaS at %dx%d: weights %.1f MiB, arena %.1f MiB, %.2f GMAC per frame\n",
                 depth->height(), depth->width(), depth->weight_bytes() / 1048576.0, depth->arena_bytes() / 1048576.0,
                 depth->macs() * 1e-9);
  std::fprintf(stderr,
               "dytanvo: arena %.1f MiB, scratch %.1f MiB, weights %.1f MiB, %.2f GMAC matching + %.2f GMAC per pose pass\n",
               vo.arena_bytes() / 1048576.0, vo.scratch_bytes() / 1048576.0, vo.weight_bytes() / 1048576.0,
               vo.matcher_macs() * 1e-9, vo.pose_macs() * 1e-9);
}

ImageView view_of(const cv::Mat& bgr) { return {bgr.data, bgr.cols, bgr.rows, bgr.step}; }

int run_sequence(const RunOptions& o) {
  Config config = tracker_config(o);
  const int iterations = check_option_combinations(o, config);
  const bool loop = iterations > 1;
  config.intrinsics = choose_intrinsics(o);
  FrameSource frames = FrameSource::open(o.images);
  if (!frames.case_skipped().empty())
    std::fprintf(stderr, "dytanvo: warning: %zu file(s) in --images %s skipped for an upper-case extension (as the "
                         "reference skips them), e.g. '%s'\n", frames.case_skipped().size(), o.images.c_str(),
                 frames.case_skipped()[0].c_str());
  Frame frame;
  if (!frames.next(frame)) throw UsageError("--images " + o.images + ": no frames");
  check_intrinsics_fit(config.intrinsics, frame.bgr.size());
  const std::optional<GroundTruth> gt = read_gt_up_front(o, frames.frame_count());
  const FrameTimes times = FrameTimes::choose(o, frames);
  // --save-vcn at one pass runs the VCN on its own: its checkpoint is read up front too.
  std::optional<weights::WeightStore> vcn_weights;
  if (o.save_vcn && !loop) vcn_weights = open_checkpoint("--seg-weights", o.seg_weights);
  config.frame_width = frame.bgr.cols;
  config.frame_height = frame.bgr.rows;
  config.profile = o.profile;
  Tracker tracker(config);  // checkpoints read, device programs planned
  Outputs out = open_outputs(o);

  std::optional<VcnEstimator> vcn;
  if (vcn_weights) vcn.emplace(TrackerInternals::context(tracker), *vcn_weights, resolve_segnet_variant(config),
                                frame.bgr.size());
  if (o.verbose) print_memory_plan(tracker, vcn);
  Odometry& vo = TrackerInternals::odometry(tracker);
  const SegNetStage* seg = TrackerInternals::segmentation(tracker);

  RunProfile profile;
  Progress progress(!o.quiet, frames.frame_count());
  std::vector<Motion> motions;
  auto t0 = Clock::now();
  tracker.track(view_of(frame.bgr));
  cv::Mat frame_t = frame.bgr;  // the first frame of the next pair
  profile.add("first frame (host + device)", ms_since(t0));
  int status = 0;
  const StopSignals stop_signals;
  bool frame_read = false;  // false while the next frame is being read, true while its pair is computed
  try {
    while ((o.max_frames == 0 || motions.size() + 1 < size_t(o.max_frames)) && !StopSignals::received() &&
           frames.next(frame)) {
      frame_read = true;
      t0 = Clock::now();
      const TrackResult r = tracker.track(view_of(frame.bgr));
      profile.add("pair (wall: host + device)", ms_since(t0));
      for (const auto& s : vo.stage_times()) profile.add("device: " + s.name, s.ms);
      profile.add_pair_dispatches(vo.dispatch_times());
      motions.push_back(Motion(Eigen::Map<const Eigen::Matrix<float, 6, 1>>(r.motion.data())));
      write_motion_line(out.motions, {r.motion.begin(), r.motion.end()});
      const size_t pair = motions.size() - 1;
      const PairResult& pr = TrackerInternals::last_pair(tracker);
      save_pair_files(out, pair, pr, r.mask.empty() || seg ? cv::Mat() : mat_of(r.mask), vo.flow_height(),
                      vo.flow_width(), /*mask_png=*/!seg);
      if (seg && o.save_mask) save_segmentation_masks(out, pair, r, frame_t);
      if (seg && o.save_vcn) save_vcn_file(out, pair, seg->vcn_result(), seg->segnet_size());
      if (o.save_depth) save_depth_files(out, pair, r.depth.data, int(r.depth.shape[0]), int(r.depth.shape[1]));
      if (out.passes) write_passes_line(*out.passes, pr.passes());
      if (vcn) {
        t0 = Clock::now();
        vcn->run(frame_t, frame.bgr);
        save_vcn_file(out, pair, vcn->read(), vcn->size());
        profile.add("VCN (device + write)", ms_since(t0));
      }
      frame_t = frame.bgr;
      progress.update(motions.size());
      frame_read = false;
    }
  } catch (const std::exception& e) {
    progress.finish();
    if (frame_read)
      std::fprintf(stderr, "dytanvo: stopped at the pair of frames %zu and %zu (%s): %s\n", frame.index - 1, frame.index,
                   frame.name.c_str(), e.what());
    else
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
  // A run stopped part-way (a signal, a damaged frame, a lost device) is evaluated on the pairs it did.
  if (gt && !motions.empty()) evaluate(o, *gt, out.dir, motions, status != 0);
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
  } catch (const Error& e) {
    std::fprintf(stderr, "dytanvo: %s\n", e.what());
    return e.kind() == Error::Kind::Configuration ? 2 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dytanvo: %s\n", e.what());
    return dynamic_cast<const UsageError*>(&e) ? 2 : 1;
  }
}

}  // namespace dytanvo::app
