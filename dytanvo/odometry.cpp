#include "dytanvo/odometry.h"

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
                           " needs the motion segmentation network, which this build does not provide yet; "
                           "use --iterations 1");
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

  const auto thresholds = threshold_schedule(config_.seg_thresh, config_.iterations);
  for (int k = 0; k < config_.iterations; ++k) {
    const std::string tag = "pose" + std::to_string(k + 1);
    program_.begin_segment(tag);
    pose_.record(flow_, mask_, raw_, tag);
    if (k + 1 < config_.iterations) {
      program_.begin_segment("segmentation" + std::to_string(k + 1));
      segmentation_->record(program_, k, raw_, thresholds[k], mask_);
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
  program_.run(segments_of_pair(pairs_));  // one submission
  ++pairs_;
  PairResult r;
  r.motion = PoseNet::scale_motion(program_.read(raw_));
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

std::vector<int> Odometry::last_pair_segments() const {
  return pairs_ > 0 ? segments_of_pair(pairs_ - 1) : std::vector<int>{};
}

std::vector<rt::DispatchTiming> Odometry::dispatch_times() const {
  std::vector<rt::DispatchTiming> out;
  for (int s : last_pair_segments()) {
    auto t = program_.timings(s);
    out.insert(out.end(), t.begin(), t.end());
  }
  return out;
}

std::vector<StageTimes> Odometry::stage_times() const {
  std::vector<StageTimes> out;
  for (int s : last_pair_segments()) out.push_back({program_.segment_name(s), program_.segment_ms(s)});
  return out;
}

}  // namespace dytanvo
