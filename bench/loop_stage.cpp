#include "loop_stage.h"

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <unistd.h>

#include <opencv2/imgproc.hpp>

#include "bench_util.h"
#include "random_weights.h"
#include "dytanvo/input/camera.h"
#include "dytanvo/input/frame_geometry.h"
#include "dytanvo/manifests/manifests.h"
#include "dytanvo/odometry.h"
#include "dytanvo/segnet_stage.h"

namespace dytanvo::bench {
namespace {

weights::WeightStore random_store(const std::vector<weights::ExpectedTensor>& manifest, const std::string& name,
                                  uint32_t seed, const std::vector<FixedTensor>& extra = {}) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("dytanvo-bench-loop-" + name + "-" + std::to_string(getpid()) + ".safetensors");
  auto store = weights::WeightStore::open(write_random_weights(manifest, path, seed, extra));
  std::filesystem::remove(path);
  return store;
}

// Raw BGR frames: a smooth random texture drifting by a few pixels per frame.
class RawFrames {
 public:
  RawFrames(int h, int w) {
    cv::Mat coarse(h / 8 + 8, w / 8 + 8, CV_8UC3);
    cv::randu(coarse, 0, 255);
    cv::resize(coarse, texture_, {w + 64, h + 64}, 0, 0, cv::INTER_CUBIC);
    size_ = {w, h};
  }
  cv::Mat next() {
    const int dx = (k_ * 3) % 48, dy = (k_ * 2) % 48;
    ++k_;
    return texture_(cv::Rect(dx, dy, size_.width, size_.height)).clone();
  }

 private:
  cv::Mat texture_;
  cv::Size size_;
  int k_ = 0;
};

std::vector<float> network_planes(const cv::Mat& bgr, const FrameGeometry& g) {
  const cv::Mat net = apply_geometry(bgr, g);
  std::vector<float> planes(size_t(3) * net.total());
  bgr_to_network_planes(net, planes.data());
  return planes;
}

nlohmann::json time_passes(rt::Context& ctx, const weights::WeightStore& flow, const weights::WeightStore& pose,
                           const weights::WeightStore& segnet, const weights::WeightStore& midas, const LoopOptions& o,
                           int iterations) {
  const cv::Size raw(o.raw_width, o.raw_height);
  const FrameGeometry geometry = plan_geometry(raw, {o.height, o.width}, false);
  const Intrinsics k{320.0 * raw.width / 640, 320.0 * raw.width / 640, raw.width / 2.0, raw.height / 2.0};
  OdometryConfig config;
  config.height = o.height, config.width = o.width, config.iterations = iterations, config.profile = true;
  std::unique_ptr<SegNetStage> stage;
  if (iterations > 1)
    stage = std::make_unique<SegNetStage>(segnet, midas, SegNetStage::Config{geometry, k, manifests::SegnetVariant::SceneFlow});
  SegNetStage* seg = stage.get();
  Odometry vo(ctx, flow, pose, config, std::move(stage));
  const cv::Mat layer = network_intrinsics_layer(k, geometry);
  std::vector<float> planes(size_t(layer.total()) * layer.channels());
  hwc_to_chw(layer, planes.data());
  vo.set_intrinsics(planes);
  RawFrames frames(o.raw_height, o.raw_width);
  cv::Mat previous = frames.next();
  vo.begin(network_planes(previous, geometry));
  const std::vector<float> mask(size_t(vo.flow_height()) * vo.flow_width(), 0.0f);
  std::map<std::string, std::vector<double>> stage_ms;
  std::vector<double> wall;
  for (int i = 0; i < o.warmup + o.pairs; ++i) {
    const cv::Mat frame = frames.next();
    if (seg) seg->set_frames(previous, frame);
    const auto t0 = std::chrono::steady_clock::now();
    vo.step(network_planes(frame, geometry), mask);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    previous = frame;
    if (i < o.warmup) continue;
    wall.push_back(ms);
    for (const auto& s : vo.stage_times()) stage_ms[s.name].push_back(s.ms);
  }
  nlohmann::json stages;
  for (const auto& [name, v] : stage_ms) stages[name] = stats(v).median;
  return {{"iterations", iterations},       {"pair_ms", stats(wall).median}, {"stages", stages},
          {"arena_bytes", vo.arena_bytes()}, {"scratch_bytes", vo.scratch_bytes()}, {"weight_bytes", vo.weight_bytes()},
          {"device_bytes", vo.arena_bytes() + vo.scratch_bytes() + vo.weight_bytes()}};
}

}  // namespace

nlohmann::json time_loop(rt::Context& ctx, const weights::WeightStore& flow, const weights::WeightStore& pose,
                         const LoopOptions& o) {
  const std::vector<FixedTensor> means{{"mean_L", {1, 3}, {0.4f, 0.4f, 0.4f}}, {"mean_R", {1, 3}, {0.4f, 0.4f, 0.4f}}};
  const auto segnet = random_store(manifests::segnet(manifests::SegnetVariant::SceneFlow), "segnet", 3, means);
  const auto midas = random_store(manifests::midas(), "midas", 4);
  nlohmann::json out = nlohmann::json::array();
  for (int n : o.iterations) out.push_back(time_passes(ctx, flow, pose, segnet, midas, o, n));
  if (o.peer) {
    const nlohmann::json request = {{"threads", o.threads}, {"raw_height", o.raw_height}, {"raw_width", o.raw_width},
                                    {"height", o.height},   {"width", o.width},           {"iterations", o.iterations},
                                    {"pairs", o.pairs},     {"warmup", o.warmup}};
    const nlohmann::json torch =
        run_json_command(o.python + " " + DYTANVO_BENCH_DIR "/peers/torch_loop.py", request.dump());
    for (auto& entry : out) entry["torch"] = torch.at(std::to_string(entry["iterations"].get<int>()));
  }
  return out;
}

}  // namespace dytanvo::bench
