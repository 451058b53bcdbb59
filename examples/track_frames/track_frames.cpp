// Tracks a list of frames with the DytanVO library and prints one motion per frame pair, in the
// layout of the command's motions.txt:
//   track_frames WEIGHTS fx,fy,cx,cy FRAME0 FRAME1 ... [--seg SEG_WEIGHTS --midas MIDAS_WEIGHTS]
// WEIGHTS is the combined vonet file (flowNet.* + flowPoseNet.*).
#include <cstdio>
#include <string>
#include <vector>

#include <dytanvo/dytanvo.h>
#include <opencv2/imgcodecs.hpp>

namespace {

dytanvo::Intrinsics parse_intrinsics(const std::string& text) {
  dytanvo::Intrinsics k;
  if (std::sscanf(text.c_str(), "%lf,%lf,%lf,%lf", &k.fx, &k.fy, &k.cx, &k.cy) != 4)
    throw dytanvo::Error(dytanvo::Error::Kind::Configuration, "intrinsics '" + text + "': expected fx,fy,cx,cy");
  return k;
}

int track(int argc, char** argv) {
  if (argc < 5) {
    std::fprintf(stderr, "usage: %s WEIGHTS fx,fy,cx,cy FRAME0 FRAME1 ... [--seg FILE --midas FILE]\n", argv[0]);
    return 2;
  }
  dytanvo::Config config;
  config.vo_weights = argv[1];
  config.intrinsics = parse_intrinsics(argv[2]);
  std::vector<std::string> frames;
  for (int i = 3; i < argc; ++i) {
    const std::string arg = argv[i];
    if ((arg == "--seg" || arg == "--midas") && i + 1 < argc)
      (arg == "--seg" ? config.seg_weights : config.midas_weights) = argv[++i];
    else
      frames.push_back(arg);
  }
  dytanvo::Tracker tracker(config);
  std::fprintf(stderr, "track_frames: %s, %d pose pass(es) per pair\n", tracker.device_name().c_str(),
               tracker.iterations());
  for (const std::string& file : frames) {
    const cv::Mat bgr = cv::imread(file);
    if (bgr.empty()) {
      std::fprintf(stderr, "track_frames: cannot read %s\n", file.c_str());
      return 1;
    }
    const dytanvo::TrackResult r = tracker.track({bgr.data, bgr.cols, bgr.rows, bgr.step});
    if (!r.has_motion) continue;
    const auto& m = r.motion;
    std::printf("%.9g %.9g %.9g %.9g %.9g %.9g\n", m[0], m[1], m[2], m[3], m[4], m[5]);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return track(argc, argv);
  } catch (const dytanvo::Error& e) {
    std::fprintf(stderr, "track_frames: %s\n", e.what());
    return e.kind() == dytanvo::Error::Kind::Configuration ? 2 : 1;
  }
}
