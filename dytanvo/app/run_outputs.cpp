#include "dytanvo/app/run_outputs.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "dytanvo/eval/trajectory_io.h"
#include "dytanvo/output/depth_io.h"
#include "dytanvo/output/flow_io.h"
#include "dytanvo/output/mask_io.h"
#include "dytanvo/output/npz_io.h"

namespace dytanvo::app {

namespace fs = std::filesystem;

namespace {

// "000042.npy", "000042.png", "000042_overlay.png": a per-pair file this command writes.
bool is_pair_file(const fs::path& p) {
  const std::string name = p.filename().string();
  if (name.size() < 10 || name.find_first_not_of("0123456789") != 6) return false;
  const std::string rest = name.substr(6);
  return rest == ".npy" || rest == ".png" || rest == ".npz" || rest.starts_with("_");
}

// An earlier run's results in `dir` (the files this command writes, nothing else), so that a
// reused --out never mixes them with the new ones.
void remove_earlier_results(const fs::path& dir) {
  for (const char* file : {"motions.txt", "trajectory.txt", "trajectory_tum.txt", "trajectory_kitti.txt",
                           "trajectory_camera.txt", "trajectory_camera_tum.txt", "trajectory_aligned.txt",
                           "trajectory.png", "metrics.json", "passes.txt"})
    fs::remove(dir / file);
  for (const char* sub : {"flow", "mask", "depth", "vcn"}) {
    std::error_code ec;
    if (!fs::is_directory(dir / sub, ec)) continue;
    for (const auto& e : fs::directory_iterator(dir / sub))
      if (e.is_regular_file() && is_pair_file(e.path())) fs::remove(e.path());
  }
}

}  // namespace

Outputs open_outputs(const RunOptions& o) {
  Outputs out;
  out.dir = o.out;
  std::error_code ec;
  fs::create_directories(out.dir, ec);
  if (ec) throw UsageError("--out " + o.out + ": cannot create the folder: " + ec.message());
  try {
    remove_earlier_results(out.dir);
  } catch (const fs::filesystem_error& e) {
    throw UsageError("--out " + o.out + ": cannot remove an earlier run's results: " + e.what());
  }
  if (o.save_flow) fs::create_directories(out.dir / "flow");
  if (o.save_mask) fs::create_directories(out.dir / "mask");
  if (o.save_depth) fs::create_directories(out.dir / "depth");
  if (o.save_vcn) fs::create_directories(out.dir / "vcn");
  out.depth = o.save_depth;
  out.vcn = o.save_vcn;
  out.flow = o.save_flow;
  out.mask = o.save_mask;
  out.motions.open(out.dir / "motions.txt", std::ios::trunc);
  if (!out.motions) throw UsageError("--out " + o.out + ": cannot write motions.txt");
  if (o.stop_eps > 0) {
    out.passes.emplace(out.dir / "passes.txt", std::ios::trunc);
    if (!*out.passes) throw UsageError("--out " + o.out + ": cannot write passes.txt");
  }
  return out;
}

namespace {

// A line that did not reach the file (a full disk, a file-size limit) stops the run, naming it.
void flush_or_throw(std::ofstream& out, const char* file) {
  out.flush();
  if (!out) throw std::runtime_error(std::string("cannot write ") + file + " in --out: " + std::strerror(errno));
}

}  // namespace

void write_passes_line(std::ofstream& out, int passes) {
  out << passes << "\n";
  flush_or_throw(out, "passes.txt");
}

void write_motion_line(std::ofstream& out, const std::vector<float>& m) {
  char line[256];
  std::snprintf(line, sizeof line, "%.9g %.9g %.9g %.9g %.9g %.9g\n", m[0], m[1], m[2], m[3], m[4], m[5]);
  out << line;
  flush_or_throw(out, "motions.txt");  // a later failure must not lose this pair
}

void save_pair_files(const Outputs& out, size_t pair, const PairResult& r, const cv::Mat& mask, int h, int w,
                     bool mask_png) {
  const std::string stem = flow_file_stem(pair);
  if (out.flow) {
    const cv::Mat flow = flow_from_network_planes(r.flow.data(), h, w);
    write_flow_npy((out.dir / "flow" / (stem + ".npy")).string(), flow);
    write_flow_png((out.dir / "flow" / (stem + ".png")).string(), flow);
  }
  if (out.mask && mask_png) write_mask_png((out.dir / "mask" / (stem + ".png")).string(), mask);
}

void save_depth_files(const Outputs& out, size_t pair, const std::vector<float>& depth, int h, int w) {
  const std::string stem = flow_file_stem(pair);
  write_depth_npy((out.dir / "depth" / (stem + ".npy")).string(), depth.data(), h, w);
  write_depth_png((out.dir / "depth" / (stem + ".png")).string(), depth.data(), h, w);
}

void save_vcn_file(const Outputs& out, size_t pair, const VcnEstimator::Result& r, cv::Size size) {
  const int64_t h = size.height, w = size.width;
  write_npz_float32((out.dir / "vcn" / (flow_file_stem(pair) + ".npz")).string(),
                    {{"flow", {2, h / 4, w / 4}, r.flow.data()},
                     {"oor", {h / 4, w / 4}, r.oor.data()},
                     {"dchange", {h, w}, r.dchange.data()},
                     {"dc_unc", {h, w}, r.dc_unc.data()}});
}

void write_trajectories(const fs::path& dir, const std::vector<Motion>& motions, const FrameTimes& times,
                        bool camera_frame) {
  const std::vector<PoseQuat> poses = compose_trajectory(motions);
  const std::vector<Eigen::Matrix4d> camera_poses = camera_frame_transforms(poses);
  write_tartan_air_poses(dir / "trajectory.txt", poses);
  write_kitti_poses(dir / "trajectory_kitti.txt", camera_poses);
  const std::vector<PoseQuat> camera_quats = camera_frame ? transforms_to_poses(camera_poses) : std::vector<PoseQuat>{};
  if (camera_frame) write_tartan_air_poses(dir / "trajectory_camera.txt", camera_quats);
  // Last: a video longer than its --timestamps is only found out here, and should keep the rest.
  const std::vector<double> seconds = times.first(poses.size());
  write_tum_poses(dir / "trajectory_tum.txt", poses, seconds);
  if (camera_frame) write_tum_poses(dir / "trajectory_camera_tum.txt", camera_quats, seconds);
}

}  // namespace dytanvo::app
