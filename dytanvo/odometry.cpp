#include "dytanvo/odometry.h"

#include <cmath>

#include "runtime/error.h"

namespace dytanvo {

std::vector<float> threshold_schedule(float seg_thresh, int iterations) {
  const int n = iterations - 1;
  std::vector<double> v;
  if (n == 1) v = {seg_thresh};
  for (int i = 0; n > 1 && i < n; ++i)
    v.push_back(i == n - 1 ? 0.95 : double(seg_thresh) + i * (0.95 - double(seg_thresh)) / (n - 1));
  std::vector<float> reversed(v.rbegin(), v.rend());
  return reversed;
}

Odometry::Odometry(rt::Context& ctx, const weights::WeightStore& flow_weights, const weights::WeightStore& pose_weights,
                   const OdometryConfig& config, std::unique_ptr<SegmentationStage> segmentation)
    : config_(config),
      program_(ctx, "dytanvo", config.fp16 ? rt::Element::F16 : rt::Element::F32),
      pwc_(program_, flow_weights, config.height, config.width),
      pose_(program_, pose_weights, config.height / 4, config.width / 4),
      segmentation_(std::move(segmentation)) {
  if (config.iterations < 1) throw rt::RuntimeError("--iterations must be at least 1");
  if (config.iterations > 1 && !segmentation_)
    throw rt::RuntimeError("--iterations " + std::to_string(config.iterations) +
                           " needs the motion segmentation network (--seg-weights and --midas-weights)");
  record();
  program_.finalize(config.profile);
}

void Odometry::record() {
  const int H = config_.height, W = config_.width, h = H / 4, w = W / 4;
  frame_ = program_.persistent({1, 3, H, W}, "frame");
  flow_ = program_.persistent({1, 2, h, w}, "flow");
  mask_ = program_.persistent({1, 1, h, w}, "mask");
  raw_ = program_.persistent({1, 6, 1, 1}, "raw_motion");
  pyramids_ = {pwc_.make_pyramid("features_a"), pwc_.make_pyramid("features_b")};

  pyramid0_segment_ = program_.begin_segment("first frame pyramid");
  pwc_.pyramid(frame_, pyramids_[0], "pyramid");

  for (int turn = 0; turn < 2; ++turn) {
    matching_segments_[turn] = program_.begin_segment("matching");
    const PwcNet::Pyramid &older = pyramids_[turn], &newer = pyramids_[1 - turn];
    pwc_.pyramid(frame_, newer, "pyramid");
    pwc_.decode(older, newer, flow_);
  }
  if (segmentation_) {
    pair_inputs_segment_ = program_.begin_segment("segmentation inputs");
    segmentation_->record_pair(program_);
  }

  const auto thresholds = threshold_schedule(config_.seg_thresh, config_.iterations);
  for (int k = 0; k < config_.iterations; ++k) {
    const std::string tag = "pose" + std::to_string(k + 1);
    pose_segments_.push_back(program_.begin_segment(tag));
    pose_.record(flow_, mask_, raw_, tag);
    if (k + 1 < config_.iterations) {
      segmentation_segments_.push_back(program_.begin_segment("segmentation" + std::to_string(k + 1)));
      segmentation_->record(program_, k, thresholds[k], mask_);
    }
  }
}

void Odometry::set_intrinsics(std::span<const float> layer) { program_.write(pose_.intrinsics_slot(), layer); }

void Odometry::begin(std::span<const float> frame0) {
  program_.write(frame_, frame0);
  program_.run(pyramid0_segment_);
  pairs_ = 0;
  begun_ = true;
}

PairResult Odometry::step(std::span<const float> frame, std::span<const float> initial_mask) {
  if (!begun_) throw rt::RuntimeError("Odometry::step before begin(): the first frame was not given");
  program_.write(frame_, frame);
  program_.write(mask_, initial_mask);
  PairResult r;
  if (segmentation_) {
    run_passes(r);
  } else {
    last_segments_ = segments_of_pair(pairs_);
    program_.run(last_segments_);  // one submission
    r.pass_motions = {PoseNet::scale_motion(program_.read(raw_))};
  }
  ++pairs_;
  r.motion = r.pass_motions.back();
  if (config_.keep_flow) {
    r.flow = program_.read(pose_.input().channels(0, 2));
  }
  return r;
}

std::vector<int> Odometry::segments_of_pair(int pair) const {
  std::vector<int> segments{matching_segments_[pair % 2]};  // this turn's matching
  for (int s = matching_segments_[1] + 1; s < program_.segment_count(); ++s) segments.push_back(s);  // the rest
  return segments;
}

void Odometry::run_passes(PairResult& r) {
  last_segments_ = {matching_segments_[pairs_ % 2], pair_inputs_segment_, pose_segments_[0]};
  program_.run(last_segments_);
  r.pass_motions = {PoseNet::scale_motion(program_.read(raw_))};
  for (int k = 0; k + 1 < config_.iterations; ++k) {
    segmentation_->set_motion(program_, k, r.pass_motions.back());
    const std::vector<int> next{segmentation_segments_[k], pose_segments_[k + 1]};
    program_.run(next);
    last_segments_.insert(last_segments_.end(), next.begin(), next.end());
    r.pass_motions.push_back(PoseNet::scale_motion(program_.read(raw_)));
    if (converged(r.pass_motions[k], r.pass_motions[k + 1])) break;
  }
}

bool Odometry::converged(const std::vector<float>& a, const std::vector<float>& b) const {
  if (config_.stop_eps <= 0) return false;
  double dt = 0, dr = 0;
  for (int i = 0; i < 3; ++i) {
    dt += (double(a[i]) - b[i]) * (double(a[i]) - b[i]);
    dr += (double(a[i + 3]) - b[i + 3]) * (double(a[i + 3]) - b[i + 3]);
  }
  return std::sqrt(dt) < config_.stop_eps && std::sqrt(dr) < config_.stop_eps;
}

std::vector<rt::DispatchTiming> Odometry::dispatch_times() const {
  std::vector<rt::DispatchTiming> out;
  for (int s : last_segments_) {
    auto t = program_.timings(s);
    out.insert(out.end(), t.begin(), t.end());
  }
  return out;
}

std::vector<StageTimes> Odometry::stage_times() const {
  std::vector<StageTimes> out;
  for (int s : last_segments_) out.push_back({program_.segment_name(s), program_.segment_ms(s)});
  return out;
}

}  // namespace dytanvo
