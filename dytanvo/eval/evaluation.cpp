#include "dytanvo/eval/evaluation.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include <Eigen/LU>
#include <Eigen/SVD>

namespace dytanvo {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

// Float32 norm in NumPy's order, because the reference's motions are float32 arrays.
float translation_norm_f(const Motion& m) { return std::sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]); }

// np.clip to [-1, 1]; NaN stays NaN (std::max(-1, NaN) would give -1, an angle of 180 degrees).
double clip_unit(double x) { return std::isnan(x) ? x : std::min(1.0, std::max(-1.0, x)); }

// RPE's compute_angle: arccos of (trace - 1) / 2, clipped to [-1, 1].
double rotation_angle(const Eigen::Matrix4d& T) {
  const double trace = T(0, 0) + T(1, 1) + T(2, 2);
  return std::acos(clip_unit((trace - 1) / 2));
}

// evaluate_kitti.rotation_error writes the same angle as 0.5 * (a + b + c - 1).
double kitti_rotation_error(const Eigen::Matrix4d& E) {
  return std::acos(clip_unit(0.5 * (E(0, 0) + E(1, 1) + E(2, 2) - 1)));
}

double translation_norm(const Eigen::Matrix4d& T) { return T.topRightCorner<3, 1>().norm(); }

Eigen::Vector3d column_mean(const Eigen::Matrix3Xd& points) { return points.rowwise().sum() / static_cast<double>(points.cols()); }

Eigen::Matrix3Xd positions_of(const std::vector<PoseQuat>& poses) {
  Eigen::Matrix3Xd xyz(3, poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) xyz.col(i) = poses[i].position;
  return xyz;
}

// Horn alignment as evaluate_ate_scale.align: rot maps the centred GT onto the centred estimate.
Eigen::Matrix3d horn_rotation(const Eigen::Matrix3Xd& model_centred, const Eigen::Matrix3Xd& data_centred) {
  const Eigen::Matrix3d W = model_centred * data_centred.transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(W.transpose(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d U = svd.matrixU();
  const Eigen::Matrix3d Vh = svd.matrixV().transpose();
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if (U.determinant() * Vh.determinant() < 0) S(2, 2) = -1;  // a reflection is not a rotation
  return U * S * Vh;
}

std::uint64_t fresh_seed() {
  std::random_device device;
  return (static_cast<std::uint64_t>(device()) << 32) | device();
}

}  // namespace

std::vector<Motion> per_frame_scale_alignment(const std::vector<Motion>& gt_motions, const std::vector<Motion>& est_motions) {
  if (gt_motions.size() != est_motions.size())
    throw std::invalid_argument("per_frame_scale_alignment: " + std::to_string(gt_motions.size()) +
                                " ground-truth motions for " + std::to_string(est_motions.size()) + " estimated ones");
  std::vector<Motion> scaled = est_motions;
  for (std::size_t i = 0; i < scaled.size(); ++i) {
    const float scale = translation_norm_f(gt_motions[i]) / translation_norm_f(est_motions[i]);
    scaled[i].head<3>() = est_motions[i].head<3>() * scale;
  }
  return scaled;
}

std::vector<PoseQuat> shift_to_origin(const std::vector<PoseQuat>& poses) {
  if (poses.empty()) return {};
  const std::vector<Eigen::Matrix4d> transforms = poses_to_transforms(poses);
  const Eigen::Matrix4d first_inverse = transforms.front().inverse();
  std::vector<PoseQuat> shifted;
  for (const Eigen::Matrix4d& T : transforms) shifted.push_back(transform_to_pose(first_inverse * T));
  return shifted;
}

double rescale_to_ground_truth(const std::vector<PoseQuat>& gt, std::vector<PoseQuat>& est) {
  double ratio_sum = 0;
  std::size_t counted = 0;
  for (std::size_t i = 0; i + 1 < gt.size() && i + 1 < est.size(); ++i) {
    const double step_gt = (gt[i + 1].position - gt[i].position).norm();
    const double step_est = (est[i + 1].position - est[i].position).norm();
    // Near-zero GT steps would make the ratio explode; the reference ignores them.
    if (!(step_gt > 1e-4)) continue;
    ratio_sum += step_est / step_gt;
    ++counted;
  }
  const double scale = counted == 0 ? kNaN : 1.0 / (ratio_sum / static_cast<double>(counted));
  for (PoseQuat& pose : est) pose.position *= scale;
  return scale;
}

AteResult compute_ate(const std::vector<PoseQuat>& gt, const std::vector<PoseQuat>& est) {
  if (gt.size() != est.size() || gt.empty())
    throw std::invalid_argument("compute_ate: trajectories of " + std::to_string(gt.size()) + " and " +
                                std::to_string(est.size()) + " poses");
  const Eigen::Matrix3Xd model = positions_of(gt), data = positions_of(est);
  const Eigen::Vector3d model_mean = column_mean(model), data_mean = column_mean(data);
  const Eigen::Matrix3Xd model_centred = model.colwise() - model_mean;
  const Eigen::Matrix3Xd data_centred = data.colwise() - data_mean;

  AteResult result;
  result.rotation = horn_rotation(model_centred, data_centred);
  // The estimate is scaled (not the GT) so that the error stays in ground-truth units.
  const double norms = model_centred.colwise().squaredNorm().sum();
  const double dots = (data_centred.array() * (result.rotation * model_centred).array()).sum();
  result.scale = norms / dots;
  result.translation = result.scale * data_mean - result.rotation * model_mean;

  const Eigen::Matrix3Xd residual = ((result.rotation * model).colwise() + result.translation) - result.scale * data;
  result.ate = std::sqrt(residual.colwise().squaredNorm().sum() / static_cast<double>(gt.size()));

  Eigen::Matrix4d gt_to_est = Eigen::Matrix4d::Identity();
  gt_to_est.topLeftCorner<3, 3>() = result.rotation;
  gt_to_est.topRightCorner<3, 1>() = result.translation;
  const Eigen::Matrix4d est_to_gt = gt_to_est.inverse();
  for (const PoseQuat& pose : est) {
    Eigen::Matrix4d T = pose_to_transform(pose);
    T.topRightCorner<3, 1>() *= result.scale;
    result.est_aligned.push_back(transform_to_pose(est_to_gt * T));
  }
  return result;
}

// --- CPython's Mersenne Twister --------------------------------------------------------------

PythonRandom::PythonRandom(std::uint64_t seed) {
  // random.seed(int) feeds the integer's 32-bit words, least significant first, to init_by_array.
  std::vector<std::uint32_t> key{static_cast<std::uint32_t>(seed)};
  if (seed >> 32) key.push_back(static_cast<std::uint32_t>(seed >> 32));
  init_genrand(19650218U);
  const std::size_t n = state_.size();
  std::size_t i = 1, j = 0;
  for (std::size_t k = std::max(n, key.size()); k > 0; --k) {
    state_[i] = (state_[i] ^ ((state_[i - 1] ^ (state_[i - 1] >> 30)) * 1664525U)) + key[j] + static_cast<std::uint32_t>(j);
    ++i, ++j;
    if (i >= n) state_[0] = state_[n - 1], i = 1;
    if (j >= key.size()) j = 0;
  }
  for (std::size_t k = n - 1; k > 0; --k) {
    state_[i] = (state_[i] ^ ((state_[i - 1] ^ (state_[i - 1] >> 30)) * 1566083941U)) - static_cast<std::uint32_t>(i);
    ++i;
    if (i >= n) state_[0] = state_[n - 1], i = 1;
  }
  state_[0] = 0x80000000U;
  index_ = static_cast<int>(n);
}

void PythonRandom::init_genrand(std::uint32_t s) {
  state_[0] = s;
  for (std::size_t i = 1; i < state_.size(); ++i)
    state_[i] = 1812433253U * (state_[i - 1] ^ (state_[i - 1] >> 30)) + static_cast<std::uint32_t>(i);
}

void PythonRandom::twist() {
  constexpr int n = 624, m = 397;
  constexpr std::uint32_t upper = 0x80000000U, lower = 0x7fffffffU, matrix_a = 0x9908b0dfU;
  for (int k = 0; k < n; ++k) {
    const std::uint32_t y = (state_[k] & upper) | (state_[(k + 1) % n] & lower);
    state_[k] = state_[(k + m) % n] ^ (y >> 1) ^ ((y & 1U) ? matrix_a : 0U);
  }
  index_ = 0;
}

std::uint32_t PythonRandom::next_uint32() {
  if (index_ >= 624) twist();
  std::uint32_t y = state_[index_++];
  y ^= y >> 11;
  y ^= (y << 7) & 0x9d2c5680U;
  y ^= (y << 15) & 0xefc60000U;
  y ^= y >> 18;
  return y;
}

std::uint32_t PythonRandom::getrandbits(int k) { return next_uint32() >> (32 - k); }

std::int64_t PythonRandom::randint(std::int64_t a, std::int64_t b) {
  const std::uint64_t width = static_cast<std::uint64_t>(b - a + 1);
  int bits = 0;
  while ((width >> bits) != 0) ++bits;  // width.bit_length()
  std::uint64_t r = getrandbits(bits);
  while (r >= width) r = getrandbits(bits);  // rejection keeps the draw uniform
  return a + static_cast<std::int64_t>(r);
}

// --- RPE ------------------------------------------------------------------------------------

namespace {
// Short trajectories use every ordered pair; longer ones (n >= sqrt(max_pairs)) a random sample.
bool draws_random_pairs(std::size_t num_poses, std::size_t max_pairs) {
  return max_pairs != 0 && static_cast<double>(num_poses) >= std::sqrt(static_cast<double>(max_pairs));
}
}  // namespace

std::vector<std::pair<std::size_t, std::size_t>> rpe_pairs(std::size_t num_poses, std::size_t max_pairs, std::uint64_t seed) {
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  if (!draws_random_pairs(num_poses, max_pairs)) {
    for (std::size_t i = 0; i < num_poses; ++i)
      for (std::size_t j = 0; j < num_poses; ++j) pairs.emplace_back(i, j);
    return pairs;
  }
  PythonRandom random(seed);
  const auto last = static_cast<std::int64_t>(num_poses) - 1;
  for (std::size_t p = 0; p < max_pairs; ++p) {
    const auto i = static_cast<std::size_t>(random.randint(0, last));
    const auto j = static_cast<std::size_t>(random.randint(0, last));
    pairs.emplace_back(i, j);
  }
  return pairs;
}

RpeResult compute_rpe(const std::vector<Eigen::Matrix4d>& gt, const std::vector<Eigen::Matrix4d>& est,
                     const RpeOptions& options) {
  if (gt.size() != est.size())
    throw std::invalid_argument("compute_rpe: trajectories of " + std::to_string(gt.size()) + " and " +
                                std::to_string(est.size()) + " poses");
  RpeResult result;
  const std::uint64_t seed = options.seed ? *options.seed : fresh_seed();
  const auto pairs = rpe_pairs(est.size(), options.max_pairs, seed);
  result.random_pairs = draws_random_pairs(est.size(), options.max_pairs);
  if (result.random_pairs) result.seed = seed;
  if (pairs.size() < 2) throw std::invalid_argument("compute_rpe: fewer than 2 pose pairs between ground truth and estimate");

  double rotation_sum = 0, translation_sum = 0;
  for (const auto& [i, j] : pairs) {
    const Eigen::Matrix4d est_delta = est[j].inverse() * est[i];
    const Eigen::Matrix4d gt_delta = gt[j].inverse() * gt[i];
    const Eigen::Matrix4d error = est_delta.inverse() * gt_delta;
    translation_sum += translation_norm(error);
    rotation_sum += rotation_angle(error);
  }
  result.num_pairs = pairs.size();
  result.rotation = rotation_sum / static_cast<double>(pairs.size());
  result.translation = translation_sum / static_cast<double>(pairs.size());
  return result;
}

// --- KITTI segment metric -------------------------------------------------------------------

std::vector<double> trajectory_distances(const std::vector<Eigen::Matrix4d>& poses) {
  std::vector<double> distances{0.0};
  for (std::size_t i = 1; i < poses.size(); ++i)
    distances.push_back(distances.back() + (poses[i - 1].topRightCorner<3, 1>() - poses[i].topRightCorner<3, 1>()).norm());
  return distances;
}

namespace {

// First frame at or after `first` that lies more than `length` further along the GT path.
std::optional<std::size_t> segment_end(const std::vector<double>& distances, std::size_t first, double length) {
  for (std::size_t i = first; i < distances.size(); ++i)
    if (distances[i] > distances[first] + length) return i;
  return std::nullopt;
}

std::vector<double> segment_lengths(bool kitti_lengths) {
  std::vector<double> lengths;
  for (int k = 1; k <= 8; ++k) lengths.push_back(kitti_lengths ? 100.0 * k : 5.0 * k);
  return lengths;
}

double mean_of(const std::vector<double>& values) {
  if (values.empty()) return kNaN;
  double sum = 0;
  for (double v : values) sum += v;
  return sum / static_cast<double>(values.size());
}

}  // namespace

KittiResult compute_kitti_metric(const std::vector<Eigen::Matrix4d>& gt, const std::vector<Eigen::Matrix4d>& est,
                               bool kitti_lengths) {
  if (gt.size() != est.size())
    throw std::invalid_argument("compute_kitti_metric: trajectories of " + std::to_string(gt.size()) + " and " +
                                std::to_string(est.size()) + " poses");
  KittiResult result;
  result.lengths = segment_lengths(kitti_lengths);
  const std::vector<double> distances = trajectory_distances(gt);
  const std::size_t num_lengths = result.lengths.size();
  std::vector<std::vector<double>> rotation_per_length(num_lengths), translation_per_length(num_lengths);
  for (std::size_t first = 0; first < gt.size(); ++first) {
    for (std::size_t l = 0; l < num_lengths; ++l) {
      const double length = result.lengths[l];
      const std::optional<std::size_t> last = segment_end(distances, first, length);
      if (!last) continue;
      const Eigen::Matrix4d gt_delta = gt[first].inverse() * gt[*last];
      const Eigen::Matrix4d est_delta = est[first].inverse() * est[*last];
      const Eigen::Matrix4d error = est_delta.inverse() * gt_delta;
      rotation_per_length[l].push_back(kitti_rotation_error(error) / length);
      translation_per_length[l].push_back(translation_norm(error) / length);
      ++result.num_segments;
    }
  }
  // Average per length first, then over the lengths that had segments.
  std::vector<double> rotation_means, translation_means;
  for (std::size_t l = 0; l < num_lengths; ++l) {
    if (rotation_per_length[l].empty()) continue;
    rotation_means.push_back(mean_of(rotation_per_length[l]) * 180 / kPi);
    translation_means.push_back(mean_of(translation_per_length[l]));
  }
  result.rotation_deg_per_m = mean_of(rotation_means);
  result.translation_ratio = mean_of(translation_means);
  return result;
}

// --- whole evaluation -----------------------------------------------------------------------

EvaluationResult evaluate_trajectory(const std::vector<PoseQuat>& gt, const std::vector<PoseQuat>& est,
                                    const EvaluationOptions& options) {
  if (gt.size() != est.size())
    throw std::invalid_argument("POSEFILE_LENGTH_ILLEGAL: " + std::to_string(gt.size()) + " ground-truth poses, " +
                                std::to_string(est.size()) + " estimated");
  EvaluationResult result;
  result.num_frames = gt.size();
  result.kitti_lengths = options.kitti_lengths;
  // RPE and the KITTI metric see both trajectories started at the origin, estimate rescaled.
  const std::vector<PoseQuat> gt_shifted = shift_to_origin(gt);
  std::vector<PoseQuat> est_shifted = shift_to_origin(est);
  result.rescale_factor = rescale_to_ground_truth(gt_shifted, est_shifted);
  const std::vector<Eigen::Matrix4d> gt_transforms = poses_to_transforms(gt_shifted);
  const std::vector<Eigen::Matrix4d> est_transforms = poses_to_transforms(est_shifted);

  // ATE uses the trajectories as given; its own alignment handles offset and scale.
  result.ate = compute_ate(gt, est);
  result.rpe = compute_rpe(gt_transforms, est_transforms, options.rpe);
  result.kitti = compute_kitti_metric(gt_transforms, est_transforms, options.kitti_lengths);
  result.gt_aligned = gt;
  return result;
}

MotionEvaluation evaluate_motions(const std::vector<PoseQuat>& gt, const std::vector<Motion>& est_motions,
                                 const EvaluationOptions& options) {
  if (gt.size() != est_motions.size() + 1)
    throw std::invalid_argument("evaluate_motions: " + std::to_string(gt.size()) + " ground-truth poses for " +
                                std::to_string(est_motions.size() + 1) + " frames (" +
                                std::to_string(est_motions.size()) + " motions); they must match");
  MotionEvaluation run;
  run.gt_motions = poses_to_motions(gt);
  run.scaled_motions = per_frame_scale_alignment(run.gt_motions, est_motions);
  run.est_poses = compose_trajectory(run.scaled_motions);
  run.result = evaluate_trajectory(gt, run.est_poses, options);
  return run;
}

// --- metrics.json ---------------------------------------------------------------------------

namespace {
nlohmann::json finite_or_null(double value) { return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr); }
}  // namespace

nlohmann::json metrics_json(const EvaluationResult& result) {
  nlohmann::json j;
  j["num_frames"] = result.num_frames;
  j["ate"] = finite_or_null(result.ate.ate);
  j["ate_scale"] = finite_or_null(result.ate.scale);
  j["scale"] = finite_or_null(result.rescale_factor);
  j["rpe_rot_rad"] = finite_or_null(result.rpe.rotation);
  j["rpe_rot_deg"] = finite_or_null(result.rpe.rotation * 180 / kPi);
  j["rpe_trans"] = finite_or_null(result.rpe.translation);
  j["rpe_pairs"] = result.rpe.num_pairs;
  j["rpe_random_pairs"] = result.rpe.random_pairs;
  j["rpe_seed"] = result.rpe.seed ? nlohmann::json(*result.rpe.seed) : nlohmann::json(nullptr);
  j["kitti_r_err_deg_per_m"] = finite_or_null(result.kitti.rotation_deg_per_m);
  j["kitti_t_err"] = finite_or_null(result.kitti.translation_ratio);
  j["kitti_segment_lengths_m"] = result.kitti.lengths;
  j["kitti_segments"] = result.kitti.num_segments;
  return j;
}

void write_metrics_json(const std::filesystem::path& file, const EvaluationResult& result) {
  std::ofstream out(file);
  if (!out) throw std::runtime_error(file.string() + ": cannot open for writing");
  out << metrics_json(result).dump(2) << '\n';
  if (!out) throw std::runtime_error(file.string() + ": write failed");
}

}  // namespace dytanvo
