// The per-pair DytanVO algorithm (spec/pipeline.md §8) on one device Program: the matcher once
// per pair (each frame's pyramid computed once and reused), then `iterations` pose passes, with
// the segmentation stage between passes producing the next mask. Flow, masks and features stay
// on the device; per pair the host uploads one frame and reads back 6 numbers (plus the flow
// when asked).
#pragma once

#include <array>

#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "dytanvo/nets/pose_net.h"
#include "dytanvo/nets/pwc_net.h"
#include "runtime/context.h"
#include "runtime/program.h"

namespace dytanvo {

// Turns the pose of pass k into the mask of pass k+1 on the device (the segmentation network,
// segnet_stage.h).
class SegmentationStage {
 public:
  virtual ~SegmentationStage() = default;
  // Records, into the current segment, what a pair computes once before its segmentation passes.
  virtual void record_pair(rt::Program& program) = 0;
  // Records, into the current segment, the computation of `mask_out` [1,1,h,w] after pose pass
  // `pass`, binarised at `threshold`.
  virtual void record(rt::Program& program, int pass, float threshold, const rt::Tensor& mask_out) = 0;
  // On the host, before segmentation pass `pass` runs: that pass's motion (pose output times
  // pose_norm).
  virtual void set_motion(rt::Program& program, int pass, std::span<const float> motion) = 0;
};

struct OdometryConfig {
  int height = 448, width = 640;  // network input
  int iterations = 1;             // pose passes per pair
  float seg_thresh = 0.7f;        // final threshold of the schedule (§8.1)
  bool profile = false;           // per-dispatch device timestamps
  bool keep_flow = false;         // read back the flow of every pair
  bool fp16 = false;              // fp16 storage of every tensor (arithmetic stays fp32; see rt::Program)
  // Stop a pair's passes early once the motion changes by less than this between two passes
  // (both the translation and the rotation vector, Euclidean norm); 0: always all passes.
  double stop_eps = 0;
};

struct PairResult {
  std::vector<float> motion;  // tx ty tz rx ry rz: the last pass's output times pose_norm
  std::vector<float> flow;    // [2, h, w] masked flow of the last pass, px/20 (keep_flow only)
  std::vector<std::vector<float>> pass_motions;  // every pass's motion, in order (the last is `motion`)
  int passes() const { return int(pass_motions.size()); }
};

struct StageTimes {
  std::string name;
  double ms = 0;
};

// The threshold used after pass k, k = 0 .. iterations-2: NumPy linspace(seg_thresh, 0.95,
// iterations-1), reversed (§8.1).
std::vector<float> threshold_schedule(float seg_thresh, int iterations);

class Odometry {
 public:
  Odometry(rt::Context& ctx, const weights::WeightStore& flow_weights, const weights::WeightStore& pose_weights,
           const OdometryConfig& config, std::unique_ptr<SegmentationStage> segmentation = nullptr);

  int flow_height() const { return config_.height / 4; }
  int flow_width() const { return config_.width / 4; }

  // The intrinsics layer [2, h, w] of this sequence (constant for a run).
  void set_intrinsics(std::span<const float> layer);
  // Frame 0 as network input [3, H, W] (BGR / 255): computes and keeps its pyramid.
  void begin(std::span<const float> frame0);
  // The next frame and the mask of pass 0 ([h, w], 1 = dynamic): runs the pair.
  PairResult step(std::span<const float> frame, std::span<const float> initial_mask);

  // Device time of each stage, and of each dispatch, in the last step (profile only).
  std::vector<StageTimes> stage_times() const;
  std::vector<rt::DispatchTiming> dispatch_times() const;
  uint64_t arena_bytes() const { return program_.arena_bytes(); }
  uint64_t weight_bytes() const { return program_.constant_bytes(); }
  uint64_t scratch_bytes() const { return program_.dedicated_bytes(); }  // e.g. Winograd buffers
  double matcher_macs() const { return pwc_.macs_per_pair(); }
  double pose_macs() const { return pose_.macs_per_pass(); }
  rt::Program& program() { return program_; }
  // The matcher's flow [1, 2, h, w] (network units: pixels / 20) and the last pose pass's mask
  // [1, 1, h, w], kept on the device.
  const rt::Tensor& flow_tensor() const { return flow_; }
  const rt::Tensor& mask_tensor() const { return mask_; }

 private:
  void record();
  // The segments pair `pair` (counted from begin()) runs without segmentation: its turn's
  // matching, then the pose pass.
  std::vector<int> segments_of_pair(int pair) const;
  // With segmentation: one submission per pose pass, the host turning each motion into the next
  // segmentation pass's geometry in between.
  void run_passes(PairResult& r);
  bool converged(const std::vector<float>& a, const std::vector<float>& b) const;

  OdometryConfig config_;
  rt::Program program_;
  PwcNet pwc_;
  PoseNet pose_;
  std::unique_ptr<SegmentationStage> segmentation_;
  rt::Tensor frame_, flow_, mask_, raw_;
  // Two pyramids taking turns: pair k reads frame t's features from pyramids_[k % 2] and writes
  // frame t+1's into the other, which pair k+1 then reads as its frame t (no copy between
  // pairs). One matching segment is recorded per turn.
  std::array<PwcNet::Pyramid, 2> pyramids_;
  int pyramid0_segment_ = 0;
  std::array<int, 2> matching_segments_{};
  int pair_inputs_segment_ = -1;
  std::vector<int> pose_segments_, segmentation_segments_;
  std::vector<int> last_segments_;  // what the last step ran
  int pairs_ = 0;  // pairs run since begin()
  bool begun_ = false;
};

}  // namespace dytanvo
