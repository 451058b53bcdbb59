// The public Tracker (include/dytanvo/dytanvo.h) over the internal Odometry and SegNetStage:
// checks the configuration, opens the checkpoints and the device, plans the programs for the
// first frame's size, and turns each frame into a motion, a pose and the outputs asked for.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>

#include <Eigen/Geometry>

#include "dytanvo/api/tracker_internals.h"
#include "dytanvo/vulkan.h"
#include "dytanvo/depth.h"
#include "dytanvo/eval/geometry.h"
#include "dytanvo/input/cow_mask.h"
#include "dytanvo/output/flow_io.h"
#include "dytanvo/output/mask_io.h"
#include "dytanvo/vcn.h"

namespace dytanvo {
namespace {

Error configuration_error(const std::string& what) { return Error(Error::Kind::Configuration, what); }

// Runs `f`, turning every internal exception into a dytanvo::Error with the same message.
template <class F>
auto guarded(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(Error::Kind::Runtime, e.what());
  }
}

bool is_listed(int v, const std::vector<int>& valid) { return std::find(valid.begin(), valid.end(), v) != valid.end(); }

void check_network_size(const Config& c) {
  if (!is_listed(c.height, valid_network_heights()) || !is_listed(c.width, valid_network_widths()))
    throw configuration_error("--size " + std::to_string(c.height) + "x" + std::to_string(c.width) +
                              ": expected a height of 320, 384, 448 or 512 and a width of 576, 640, 704 or 768");
}

struct NetworkWeights {
  weights::WeightStore flow, pose;
};

NetworkWeights open_network_weights(const Config& c) {
  if (!c.vo_weights.empty()) {
    if (!c.flow_weights.empty() || !c.pose_weights.empty())
      throw configuration_error("--vo-weights replaces --flow-weights and --pose-weights; give one or the other");
    auto vo = open_checkpoint("--vo-weights", c.vo_weights);
    return {vo.prefixed("flowNet."), vo.prefixed("flowPoseNet.")};
  }
  if (c.flow_weights.empty() || c.pose_weights.empty())
    throw configuration_error("weights: give --flow-weights FILE and --pose-weights FILE, or --vo-weights FILE");
  return {open_checkpoint("--flow-weights", c.flow_weights), open_checkpoint("--pose-weights", c.pose_weights)};
}

std::vector<float> network_frame(const cv::Mat& bgr, const FrameGeometry& geometry) {
  const cv::Mat net = apply_geometry(bgr, geometry);
  std::vector<float> planes(size_t(3) * net.total());
  bgr_to_network_planes(net, planes.data());
  return planes;
}

std::vector<float> to_planes(const cv::Mat& hwc) {
  std::vector<float> planes(size_t(hwc.total()) * hwc.channels());
  hwc_to_chw(hwc, planes.data());
  return planes;
}

Pose pose_of(const Eigen::Matrix4d& transform) {
  const PoseQuat q = transforms_to_poses({transform})[0];
  return {{q.position.x(), q.position.y(), q.position.z()}, {q.quat[0], q.quat[1], q.quat[2], q.quat[3]}};
}

Eigen::Matrix4d transform_of(const Pose& p) {
  PoseQuat q;
  q.position = {p.position[0], p.position[1], p.position[2]};
  q.quat = {p.quaternion[0], p.quaternion[1], p.quaternion[2], p.quaternion[3]};
  return poses_to_transforms({q})[0];
}

cv::Mat image_of(const ImageView& v) {
  if (!v.data || v.width <= 0 || v.height <= 0)
    throw configuration_error("track(): an empty image (expected 8-bit BGR pixels, width and height > 0)");
  const size_t row = v.row_bytes ? v.row_bytes : size_t(v.width) * 3;
  if (row < size_t(v.width) * 3)
    throw configuration_error("track(): row_bytes " + std::to_string(row) + " is less than width * 3 = " +
                              std::to_string(v.width * 3));
  return cv::Mat(v.height, v.width, CV_8UC3, const_cast<uint8_t*>(v.data), row);
}

Array array_of(std::vector<float> data, std::vector<int64_t> shape) { return {std::move(data), std::move(shape)}; }

Array array_of(const cv::Mat& m) {
  const cv::Mat c = m.isContinuous() ? m : m.clone();
  const float* p = c.ptr<float>();
  std::vector<int64_t> shape{c.rows, c.cols};
  if (c.channels() > 1) shape.push_back(c.channels());
  return {std::vector<float>(p, p + c.total() * c.channels()), shape};
}

}  // namespace

weights::WeightStore open_checkpoint(const char* option, const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw configuration_error(std::string(option) + " " + path +
                              " is a folder; expected a checkpoint file (.pkl, .pth, .pt or .safetensors)");
  try {
    return weights::WeightStore::open(path);
  } catch (const std::exception& e) {
    throw Error(Error::Kind::Runtime, std::string(option) + ": " + e.what());
  }
}

manifests::SegnetVariant resolve_segnet_variant(const Config& c) {
  if (c.seg_variant.empty()) return segnet_variant_from_name(c.seg_weights);
  if (c.seg_variant != "sf" && c.seg_variant != "kitti")
    throw configuration_error("--seg-variant " + c.seg_variant + ": expected sf or kitti");
  return c.seg_variant == "kitti" ? manifests::SegnetVariant::Kitti : manifests::SegnetVariant::SceneFlow;
}

int resolve_iterations(const Config& c) {
  const bool loop_weights = !c.seg_weights.empty() && !c.midas_weights.empty();
  if (c.iterations < 0) throw configuration_error("--iterations " + std::to_string(c.iterations) + ": expected > 0");
  const int iterations = c.iterations > 0 ? c.iterations : loop_weights ? 2 : 1;
  if (iterations > 1 && !loop_weights) {
    std::string missing = c.seg_weights.empty() ? "--seg-weights" : "";
    if (c.midas_weights.empty()) missing += std::string(missing.empty() ? "" : " and ") + "--midas-weights";
    throw configuration_error("--iterations " + std::to_string(iterations) + " runs the motion segmentation network "
                              "between the pose passes; it needs " + missing + " FILE");
  }
  if (iterations > 1 && c.fp16)
    throw configuration_error("--fp16 with --iterations " + std::to_string(iterations) + ": the segmentation loop runs "
                              "in fp32 only (fp16 cost volumes move the flow by tenths of a pixel); drop --fp16");
  if (c.stop_eps < 0 || !std::isfinite(c.stop_eps)) throw configuration_error("--stop-eps must be a number >= 0");
  if (c.stop_eps > 0 && iterations == 1) throw configuration_error("--stop-eps needs more than one pass (--iterations N > 1)");
  if (!(c.seg_thresh >= 0 && c.seg_thresh <= 1)) throw configuration_error("--seg-thresh must be in [0, 1]");
  if (c.want_depth && c.midas_weights.empty()) throw configuration_error("--save-depth needs --midas-weights FILE");
  if (!c.seg_variant.empty() && c.seg_weights.empty())
    throw configuration_error("--seg-variant " + c.seg_variant + " is given without --seg-weights FILE");
  return iterations;
}

void check_intrinsics_fit(const Intrinsics& k, cv::Size raw) {
  const float fx = float(k.fx), fy = float(k.fy);
  char what[160];
  std::snprintf(what, sizeof what, "intrinsics fx=%g fy=%g cx=%g cy=%g", k.fx, k.fy, k.cx, k.cy);
  if (!std::isfinite(fx) || !std::isfinite(fy) || fx <= 0 || fy <= 0)
    throw configuration_error(std::string(what) + ": focal lengths must be finite and > 0 in float32");
  if (!(k.cx >= 0 && k.cx <= raw.width && k.cy >= 0 && k.cy <= raw.height))
    throw configuration_error(std::string(what) + ": the principal point is outside the " + std::to_string(raw.width) +
                              "x" + std::to_string(raw.height) + " frame (are they for another image size?)");
}

Intrinsics preset_intrinsics(const std::string& dataset, bool sceneflow_15mm) {
  return guarded([&] { return dataset_intrinsics(dataset, sceneflow_15mm); });
}

Intrinsics kitti_intrinsics(const std::string& calib_path) {
  return guarded([&] { return read_kitti_calibration(calib_path); });
}

Pose ned_to_camera(const Pose& ned) { return pose_of(ned_to_camera(transform_of(ned))); }

struct Tracker::Impl {
  Config config;
  int iterations = 1;
  NetworkWeights weights;
  std::optional<weights::WeightStore> seg_weights, midas_weights;
  std::unique_ptr<rt::Context> ctx;

  // Planned for one raw frame size.
  std::optional<cv::Size> raw;
  FrameGeometry geometry;
  std::unique_ptr<Odometry> vo;
  SegNetStage* segmentation = nullptr;  // owned by vo
  std::optional<DepthEstimator> depth;  // want_depth without the loop
  std::vector<float> thresholds;

  // The sequence.
  LegacyRandomState rng{0};
  cv::Mat previous;  // frame t of the next pair (a copy: the caller's pixels are not kept)
  std::vector<Pose> trajectory;
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  PairResult last;

  // The checkpoints are read before the device is touched: a wrong file costs no device time.
  Impl(const Config& c, const SharedDevice* shared)
      : config(c), iterations(resolve_iterations(c)), weights(open_network_weights(c)) {
    check_network_size(c);
    if (iterations > 1 || c.want_depth) midas_weights = open_checkpoint("--midas-weights", c.midas_weights);
    if (iterations > 1) seg_weights = open_checkpoint("--seg-weights", c.seg_weights);
    thresholds = threshold_schedule(c.seg_thresh, iterations);
    rt::ContextOptions co;
    co.device = c.device;
    co.validation = c.validation;
    co.verbose = c.verbose;
    if (shared)
      ctx = std::make_unique<rt::Context>(
          rt::ExternalDevice{shared->instance, shared->physical_device, shared->device, shared->queue_family,
                             shared->queue, shared->storage_buffer_16bit, shared->shader_int64,
                             shared->external_memory_host},
          co);
    else
      ctx = std::make_unique<rt::Context>(co);
    rng = LegacyRandomState(c.seed);
    if (c.frame_width > 0 || c.frame_height > 0) plan({c.frame_width, c.frame_height});
  }

  void plan(cv::Size size) {
    if (raw) {
      if (*raw != size)
        throw configuration_error("frame " + std::to_string(trajectory.size()) + " is " + size_text(size) +
                                  ", but the sequence's frames are " + size_text(*raw));
      return;
    }
    if (size.width <= 0 || size.height <= 0) throw configuration_error("frame size " + size_text(size) + ": expected > 0");
    check_intrinsics_fit(config.intrinsics, size);
    geometry = plan_geometry(size, {config.height, config.width}, config.kitti_geometry);
    OdometryConfig oc;
    oc.height = config.height;
    oc.width = config.width;
    oc.iterations = iterations;
    oc.stop_eps = config.stop_eps;
    oc.seg_thresh = config.seg_thresh;
    oc.keep_flow = config.want_flow;
    oc.profile = config.profile;
    oc.fp16 = config.fp16;
    std::unique_ptr<SegNetStage> stage;
    if (iterations > 1)
      stage = std::make_unique<SegNetStage>(*seg_weights, *midas_weights,
                                            SegNetStage::Config{geometry, config.intrinsics, resolve_segnet_variant(config)});
    segmentation = stage.get();
    vo = std::make_unique<Odometry>(*ctx, weights.flow, weights.pose, oc, std::move(stage));
    vo->set_intrinsics(to_planes(network_intrinsics_layer(config.intrinsics, geometry)));
    if (config.want_depth && iterations == 1) depth.emplace(*ctx, *midas_weights, size, config.fp16);
    raw = size;
  }

  TrackResult track(const cv::Mat& bgr) {
    plan(bgr.size());
    TrackResult r;
    r.frame = trajectory.size();
    if (r.frame == 0) {
      vo->begin(network_frame(bgr, geometry));
    } else {
      step(bgr, r);
    }
    r.pose = pose_of(pose);
    trajectory.push_back(r.pose);
    if (segmentation || depth) previous = bgr.clone();  // only they read frame t again
    return r;
  }

  void step(const cv::Mat& bgr, TrackResult& r) {
    const int h = vo->flow_height(), w = vo->flow_width();
    const auto input = network_frame(bgr, geometry);
    const cv::Mat mask = config.cow_initial_mask ? cow_mask(h, w, rng) : cv::Mat::zeros(h, w, CV_32F);
    const std::vector<float> mask_plane(mask.ptr<float>(), mask.ptr<float>() + size_t(h) * w);
    if (segmentation) segmentation->set_frames(previous, bgr);
    last = vo->step(input, mask_plane);
    for (float v : last.motion)
      if (!std::isfinite(v))
        throw Error(Error::Kind::Runtime, "pair " + std::to_string(r.frame - 1) +
                                              " gave a non-finite motion (NaN or Inf); not written");
    r.has_motion = true;
    std::copy(last.motion.begin(), last.motion.end(), r.motion.begin());
    for (const auto& m : last.pass_motions) r.pass_motions.push_back({m[0], m[1], m[2], m[3], m[4], m[5]});
    pose = pose * motion_to_transform(Motion(Eigen::Map<const Eigen::Matrix<float, 6, 1>>(last.motion.data())));
    if (config.want_flow) r.flow = array_of(flow_from_network_planes(last.flow.data(), h, w));
    if (config.want_mask) fill_mask(mask, r);
    if (config.want_depth) r.depth = array_of(segmentation ? segmentation->depth() : depth->estimate(previous),
                                              {kMidasHeight, segmentation ? segmentation->depth_width() : depth->width()});
  }

  // With segmentation: every segmentation pass's probabilities and the final binary mask at the
  // raw size; without: the pose network's (cow) mask.
  void fill_mask(const cv::Mat& initial_mask, TrackResult& r) const {
    if (!segmentation || last.passes() < 2) {
      r.mask = array_of(initial_mask);
      return;
    }
    const cv::Size size = *raw;
    const size_t plane = size_t(size.area());
    std::vector<float> probs;
    r.mask_probabilities.shape = {last.passes() - 1, size.height, size.width};
    for (int k = 0; k + 1 < last.passes(); ++k) {
      probs = segmentation->probabilities(k);
      r.mask_probabilities.data.insert(r.mask_probabilities.data.end(), probs.begin(), probs.begin() + plane);
    }
    r.mask = array_of(binary_mask_from_probabilities(probs.data(), size, thresholds[last.passes() - 2]));
  }

  void reset() {
    trajectory.clear();
    pose.setIdentity();
    rng = LegacyRandomState(config.seed);
    previous.release();
  }
};

Tracker::Tracker(const Config& config) : impl_(guarded([&] { return std::make_unique<Impl>(config, nullptr); })) {}
Tracker::Tracker(const Config& config, const SharedDevice& device)
    : impl_(guarded([&] { return std::make_unique<Impl>(config, &device); })) {}
Tracker::~Tracker() = default;
Tracker::Tracker(Tracker&&) noexcept = default;
Tracker& Tracker::operator=(Tracker&&) noexcept = default;

TrackResult Tracker::track(const ImageView& bgr) {
  return guarded([&] { return impl_->track(image_of(bgr)); });
}

void Tracker::reset() { impl_->reset(); }
std::size_t Tracker::frames() const { return impl_->trajectory.size(); }
std::vector<Pose> Tracker::trajectory() const { return impl_->trajectory; }
int Tracker::iterations() const { return impl_->iterations; }
std::string Tracker::device_name() const { return impl_->ctx->info().name; }
std::uint64_t Tracker::validation_messages() const { return impl_->ctx->validation_messages(); }

DeviceArray TrackerInternals::device_array(Tracker& t, bool flow) {
  return guarded([&] {
    if (t.frames() < 2)
      throw configuration_error(std::string(flow ? "device_flow" : "device_mask") +
                                "(): no frame pair has been tracked yet");
    const Odometry& vo = *t.impl_->vo;
    const rt::Tensor& tensor = flow ? vo.flow_tensor() : vo.mask_tensor();
    const auto region = t.impl_->vo->program().device_region(tensor);
    std::vector<int64_t> shape{vo.flow_height(), vo.flow_width()};
    if (flow) shape.insert(shape.begin(), 2);
    return DeviceArray{region.buffer, region.offset, region.bytes, shape, tensor.element() == rt::Element::F16};
  });
}

DeviceArray device_flow(Tracker& tracker) { return TrackerInternals::device_array(tracker, true); }
DeviceArray device_mask(Tracker& tracker) { return TrackerInternals::device_array(tracker, false); }

void TrackerInternals::plan(Tracker& t, cv::Size raw) {
  guarded([&] { t.impl_->plan(raw); });
}
rt::Context& TrackerInternals::context(Tracker& t) { return *t.impl_->ctx; }
Odometry& TrackerInternals::odometry(Tracker& t) { return *t.impl_->vo; }
SegNetStage* TrackerInternals::segmentation(Tracker& t) { return t.impl_->segmentation; }
const DepthEstimator* TrackerInternals::depth(Tracker& t) { return t.impl_->depth ? &*t.impl_->depth : nullptr; }
const weights::WeightStore* TrackerInternals::seg_weights(Tracker& t) {
  return t.impl_->seg_weights ? &*t.impl_->seg_weights : nullptr;
}
const FrameGeometry& TrackerInternals::geometry(Tracker& t) { return t.impl_->geometry; }
const PairResult& TrackerInternals::last_pair(Tracker& t) { return t.impl_->last; }
const std::vector<float>& TrackerInternals::thresholds(Tracker& t) { return t.impl_->thresholds; }

}  // namespace dytanvo
