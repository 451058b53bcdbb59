// DytanVO on Vulkan as a library: monocular visual odometry for dynamic scenes.
//
//   dytanvo::Config config;
//   config.vo_weights = "vonet_ft.pkl";
//   config.seg_weights = "segnet-sf.pth";  config.midas_weights = "midas_v21_384.pt";
//   config.intrinsics = {320, 320, 320, 240};
//   dytanvo::Tracker tracker(config);           // opens the device, reads every checkpoint
//   for (each BGR frame) {
//     dytanvo::TrackResult r = tracker.track({pixels, width, height});
//     if (r.has_motion) use(r.motion, r.pose);
//   }
//
// Errors are thrown as dytanvo::Error, with the messages the `dytanvo` command prints.
// Everything here is plain C++17 and the standard library; no OpenCV or Eigen types.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

// What the shared library exports; everything else in it stays internal.
#if defined(__GNUC__)
#define DYTANVO_API __attribute__((visibility("default")))
#else
#define DYTANVO_API
#endif

// Vulkan's dispatchable handles as <vulkan/vulkan.h> declares them, so that this header needs no
// Vulkan headers (repeating the identical typedefs is allowed where both are included).
typedef struct VkInstance_T* VkInstance;
typedef struct VkPhysicalDevice_T* VkPhysicalDevice;
typedef struct VkDevice_T* VkDevice;
typedef struct VkQueue_T* VkQueue;

namespace dytanvo {

// Kind::Configuration: a mistake in the Config or in how the tracker is used (the command exits
// 2 for these); Kind::Runtime: a file, frame or device failure (exit 1).
class DYTANVO_API Error : public std::runtime_error {
 public:
  enum class Kind { Configuration, Runtime };
  Error(Kind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}
  Kind kind() const noexcept { return kind_; }

 private:
  Kind kind_;
};

// Pinhole intrinsics at the raw frame size. The stereo baseline (metres) is read only by the
// KITTI segmentation network's depth scale; kitti_intrinsics sets it.
struct Intrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::optional<double> baseline;
};
// The command's --dataset presets: kitti, airdos, tartanair, sceneflow (sceneflow_15mm for its
// 15 mm lens), rs_d435, commaai.
DYTANVO_API Intrinsics preset_intrinsics(const std::string& dataset, bool sceneflow_15mm = false);
// fx, fy, cx, cy from P2 of a KITTI calib.txt, the baseline from P2 and P3. Both throw Error.
DYTANVO_API Intrinsics kitti_intrinsics(const std::string& calib_path);

struct Config {
  // Checkpoints: the released .pkl/.pth/.pt files or weights_tool's .safetensors. vo_weights
  // (vonet_ft.pkl) replaces flow_weights + pose_weights. seg_weights with midas_weights run the
  // motion segmentation network between the pose passes.
  std::string vo_weights, flow_weights, pose_weights, seg_weights, midas_weights;
  std::string seg_variant;  // "sf", "kitti", or empty: from the seg_weights path, as the reference

  Intrinsics intrinsics;        // required (preset_intrinsics, kitti_intrinsics)
  bool kitti_geometry = false;  // KITTI's resize to width 1226 before the crop
  int height = 448, width = 640;  // network input: height 320/384/448/512, width 576/640/704/768

  int iterations = 0;       // pose passes per frame pair; 0: 2 with the segmentation weights, else 1
  double stop_eps = 0;      // > 0: stop a pair's passes once the motion changes by less than this
  float seg_thresh = 0.7f;  // final foreground threshold
  bool cow_initial_mask = true;  // the first pass's mask: a random cow mask (the reference), or none
  std::uint32_t seed = 0;        // of the cow masks
  bool fp16 = false;             // fp16 storage (one pose pass only)

  std::string device;  // Vulkan device index or name substring; empty: $DYTANVO_DEVICE, else the best
  bool validation = false, verbose = false;
  bool profile = false;  // device timestamps around every dispatch (the command's --profile)

  // What track() returns beside the motion (each costs a device-to-host copy per frame).
  bool want_flow = false, want_mask = false, want_depth = false;
  // The raw frame size, when known: the device programs are then planned in the constructor
  // (a size the device cannot run is refused there). Otherwise at the first track().
  int frame_width = 0, frame_height = 0;
};

// The application's own Vulkan device (a renderer or a camera pipeline sharing its GPU), instead of
// one the tracker opens. The instance must be Vulkan 1.1 or later and outlive the tracker, which
// never destroys what it is given. The flags say which optional features the application
// enabled on `device`; the tracker uses only those. While track() runs, nothing else may submit
// to `queue` (Vulkan's external synchronisation rule); other queues are free.
struct SharedDevice {
  VkInstance instance = nullptr;
  VkPhysicalDevice physical_device = nullptr;
  VkDevice device = nullptr;
  std::uint32_t queue_family = 0;  // a family with compute
  VkQueue queue = nullptr;
  bool storage_buffer_16bit = false;  // storageBuffer16BitAccess (for Config::fp16)
  bool shader_int64 = false;          // shaderInt64 (faster stores on some drivers)
  bool external_memory_host = false;  // VK_EXT_external_memory_host (CPU drivers)
};

// A dense float array, row-major, with its shape.
struct Array {
  std::vector<float> data;
  std::vector<std::int64_t> shape;
  bool empty() const { return data.empty(); }
};

// Camera-to-world pose; NED body axes (x forward, y right, z down) as the reference's
// trajectory files, quaternion (x, y, z, w).
struct Pose {
  std::array<double, 3> position{0, 0, 0};
  std::array<double, 4> quaternion{0, 0, 0, 1};
};
// The same pose in the camera convention (x right, y down, z forward).
DYTANVO_API Pose ned_to_camera(const Pose& ned);

// 8-bit BGR pixels, interleaved, as cv::imread returns them; not copied beyond track().
struct ImageView {
  const std::uint8_t* data = nullptr;
  int width = 0, height = 0;
  std::size_t row_bytes = 0;  // 0: width * 3
};

struct TrackResult {
  std::size_t frame = 0;    // index in the sequence (0: the first frame)
  bool has_motion = false;  // false for the first frame
  std::array<float, 6> motion{};  // tx ty tz rx ry rz, previous frame -> this one (motions.txt)
  Pose pose;                      // of this frame; frame 0 is the identity
  std::vector<std::array<float, 6>> pass_motions;  // every pose pass's motion (the last is `motion`)
  Array flow;                // want_flow: [h/4, w/4, 2] the last pass's masked flow, pixels of that grid
  Array mask_probabilities;  // want_mask, with segmentation: [passes-1, H_raw, W_raw]
  Array mask;                // want_mask: the last pass's input mask (1 = dynamic); [H_raw, W_raw]
                             // with segmentation, else [h/4, w/4]
  Array depth;               // want_depth: MiDaS inverse depth of the previous frame, [448, Wm]
};

// One frame sequence on one device. Not thread-safe: call it from one thread at a time (different
// Trackers may run on different threads). Results are copies the caller owns.
class DYTANVO_API Tracker {
 public:
  explicit Tracker(const Config& config);  // throws Error
  // On the application's device (Config::device and Config::validation do not apply).
  Tracker(const Config& config, const SharedDevice& device);
  ~Tracker();
  Tracker(Tracker&&) noexcept;
  Tracker& operator=(Tracker&&) noexcept;

  // The next frame of the sequence; every frame must have the first frame's size. Throws Error;
  // after a Runtime error the tracker keeps its trajectory, and reset() starts over.
  TrackResult track(const ImageView& bgr);
  // Starts a new sequence (the device programs and weights are kept for frames of the same size).
  void reset();

  std::size_t frames() const;           // tracked since the start or reset()
  std::vector<Pose> trajectory() const;  // one pose per tracked frame
  int iterations() const;               // pose passes per pair
  std::string device_name() const;
  // Warnings and errors of the validation layer so far (Config::validation; 0 without it).
  std::uint64_t validation_messages() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  friend struct TrackerInternals;
};

}  // namespace dytanvo
