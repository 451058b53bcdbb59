// Scale alignment and the reference evaluator (spec/pipeline.md §11.3, §12; upstream
// evaluator/*.py): ATE with Horn alignment and the estimate scaled onto the ground truth, RPE
// over frame pairs, and the reference's KITTI-style segment metric (deg/m and m/m).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "dytanvo/eval/geometry.h"

namespace dytanvo {

// §11.3: t_est,i *= ‖t_gt,i‖ / ‖t_est,i‖ in float32; rotations unchanged. A zero estimated
// translation gives inf/nan exactly like the reference (not guarded).
std::vector<Motion> per_frame_scale_alignment(const std::vector<Motion>& gt_motions, const std::vector<Motion>& est_motions);

// shift0: every pose left-multiplied by the inverse of the first (quaternions re-derived).
std::vector<PoseQuat> shift_to_origin(const std::vector<PoseQuat>& poses);
// rescale: est positions *= 1 / mean(d_est,i / d_gt,i) over steps with d_gt,i > 1e-4
// (d = length of consecutive position differences). Returns that factor (NaN if no step counts).
double rescale_to_ground_truth(const std::vector<PoseQuat>& gt, std::vector<PoseQuat>& est);

struct AteResult {
  double ate = 0;                          // RMS position error, ground-truth units
  double scale = 1;                        // s applied to the estimate
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // maps GT onto the scaled estimate
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  std::vector<PoseQuat> est_aligned;       // estimate scaled by s and moved into the GT frame
};
// §12.5 on the positions of the trajectories as given.
AteResult compute_ate(const std::vector<PoseQuat>& gt, const std::vector<PoseQuat>& est);

// CPython's `random` (MT19937, init_by_array seeding, randint via getrandbits rejection), so a
// seeded C++ run draws the same RPE pairs as `random.seed(seed)` would in the reference.
class PythonRandom {
 public:
  explicit PythonRandom(std::uint64_t seed);
  std::uint32_t next_uint32();
  std::uint32_t getrandbits(int k);  // 1 <= k <= 32
  std::int64_t randint(std::int64_t a, std::int64_t b);  // inclusive, b - a < 2^32

 private:
  void init_genrand(std::uint32_t s);
  void twist();
  std::array<std::uint32_t, 624> state_{};
  int index_ = 624;
};

struct RpeOptions {
  std::size_t max_pairs = 10000;       // 0: all pairs
  std::optional<std::uint64_t> seed;  // for trajectories with >= sqrt(max_pairs) poses; none: random
};
struct RpeResult {
  double rotation = 0;     // mean rotation error, radians
  double translation = 0;  // mean translation error
  std::size_t num_pairs = 0;
  bool random_pairs = false;
  std::optional<std::uint64_t> seed;  // the seed that drew the pairs (set when random_pairs)
};
// §12.6: all ordered pairs (i = j included) when n < sqrt(max_pairs), else max_pairs random
// pairs. Throws std::invalid_argument with fewer than 2 pairs, like the reference.
RpeResult compute_rpe(const std::vector<Eigen::Matrix4d>& gt, const std::vector<Eigen::Matrix4d>& est,
                     const RpeOptions& options = {});
std::vector<std::pair<std::size_t, std::size_t>> rpe_pairs(std::size_t num_poses, std::size_t max_pairs, std::uint64_t seed);

struct KittiResult {
  double rotation_deg_per_m = 0;  // NaN when no segment fits (short sequences)
  double translation_ratio = 0;   // m/m, not percent
  std::vector<double> lengths;    // the segment lengths tried
  std::size_t num_segments = 0;
};
// §12.7; `kitti_lengths`: 100..800 m, otherwise 5..40 m.
KittiResult compute_kitti_metric(const std::vector<Eigen::Matrix4d>& gt, const std::vector<Eigen::Matrix4d>& est,
                               bool kitti_lengths);
std::vector<double> trajectory_distances(const std::vector<Eigen::Matrix4d>& poses);

struct EvaluationOptions {
  bool kitti_lengths = false;  // the reference passes kittitype = (dataset == kitti)
  RpeOptions rpe;
};
struct EvaluationResult {
  std::size_t num_frames = 0;
  double rescale_factor = 1;  // the reference's printed "Scale" (rescale of the shifted trajectories)
  AteResult ate;
  RpeResult rpe;
  KittiResult kitti;
  std::vector<PoseQuat> gt_aligned;  // the ground truth as given (the reference returns it unchanged)
  bool kitti_lengths = false;
};
// evaluate_one_trajectory(gt, est, scale=True, kittitype): throws std::invalid_argument
// "POSEFILE_LENGTH_ILLEGAL" when the lengths differ.
EvaluationResult evaluate_trajectory(const std::vector<PoseQuat>& gt, const std::vector<PoseQuat>& est,
                                    const EvaluationOptions& options = {});

// The pipeline's ground-truth path (§11.2-§12): GT motions, per-frame scale alignment,
// composition, evaluation. `est_motions` has one motion per frame pair (gt.size() - 1).
struct MotionEvaluation {
  std::vector<Motion> gt_motions;
  std::vector<Motion> scaled_motions;
  std::vector<PoseQuat> est_poses;  // composed from scaled_motions
  EvaluationResult result;
};
MotionEvaluation evaluate_motions(const std::vector<PoseQuat>& gt, const std::vector<Motion>& est_motions,
                                 const EvaluationOptions& options = {});

// metrics.json content; NaN/inf become null.
nlohmann::json metrics_json(const EvaluationResult& result);
void write_metrics_json(const std::filesystem::path& file, const EvaluationResult& result);

}  // namespace dytanvo
