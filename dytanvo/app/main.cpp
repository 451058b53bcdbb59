// The `dytanvo` command: `dytanvo run ...` estimates the camera trajectory of an image sequence;
// `dytanvo devices` lists the Vulkan devices it can use.
#include <CLI/CLI.hpp>

#include <cstdio>

#include "dytanvo/app/run_options.h"
#include "runtime/context.h"

namespace {

using dytanvo::app::RunOptions;

// "> 0", said with the option's name (CLI::PositiveNumber prints its internal range).
CLI::Validator positive(const std::string& option) {
  return CLI::Validator(
      [option](std::string& value) -> std::string {
        double v = 0;
        return CLI::detail::lexical_cast(value, v) && v > 0 ? "" : option + " must be a number > 0, got '" + value + "'";
      },
      "> 0");
}

void add_run_options(CLI::App& run, RunOptions& o) {
  run.add_option("--images", o.images, "folder of .png/.jpg frames (sorted by name) or a video file")->required();
  run.add_option("--size", o.size, "network input HxW: height 320/384/448/512, width 576/640/704/768")
      ->capture_default_str();
  auto* intr = run.add_option("--intrinsics", o.intrinsics, "camera intrinsics fx,fy,cx,cy at the raw frame size")
                   ->each([&o](const std::string&) { o.intrinsics_given = true; });
  run.add_option("--dataset", o.dataset, "intrinsics preset: kitti, airdos, tartanair, sceneflow, rs_d435, commaai")
      ->capture_default_str();
  run.add_option("--kitti-calib", o.kitti_calib, "KITTI calib.txt (implies the KITTI resize path)")->excludes(intr);
  run.add_option("--flow-weights", o.flow_weights, "matching network weights (flownet.pkl or .safetensors)");
  run.add_option("--pose-weights", o.pose_weights, "pose network weights (posenet.pkl or .safetensors)");
  run.add_option("--vo-weights", o.vo_weights, "combined weights (vonet_ft.pkl: flowNet.* + flowPoseNet.*)");
  run.add_option("--seg-weights", o.seg_weights, "segmentation network weights (segnet-sf.pth / segnet-kitti.pth)");
  run.add_option("--seg-variant", o.seg_variant,
                 "segmentation checkpoint variant: sf (two depth-change outputs) or kitti; default: kitti where the "
                 "--seg-weights path contains 'kitti', as the reference decides")
      ->check(CLI::IsMember({"sf", "kitti"}));
  run.add_option("--midas-weights", o.midas_weights, "MiDaS v2.1 weights (midas_v21_384.pt)");
  run.add_option("--iterations", o.iterations,
                 "pose passes per frame pair, with the segmentation network between them (default: 2 with "
                 "--seg-weights and --midas-weights, as the reference; 1 without them)")
      ->check(positive("--iterations"));
  run.add_option("--stop-eps", o.stop_eps,
                 "stop a pair's passes once the motion changes by less than E between two passes (translation and "
                 "rotation vector norms); the passes used go to passes.txt")
      ->check(positive("--stop-eps"));
  run.add_option("--seg-thresh", o.seg_thresh, "final foreground threshold")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  run.add_option("--init-mask", o.init_mask, "mask of the first pass: cow (random, as the reference) or none (all static)")
      ->capture_default_str()
      ->check(CLI::IsMember({"cow", "none"}));
  run.add_option("--seed", o.seed, "seed of the cow masks (reproducible runs)")->capture_default_str();
  run.add_option("--out", o.out, "output folder (created)")->required();
  run.add_flag("--save-flow", o.save_flow, "write flow/NNNNNN.npy (h x w x 2, x20) and a colour PNG per pair");
  run.add_flag("--save-mask", o.save_mask,
               "per pair: with segmentation, mask/NNNNNN_iterK_prob.npy (the probabilities of segmentation pass K at "
               "the raw size), mask/NNNNNN.png (the final binary mask, raw size) and mask/NNNNNN_overlay.png; at one "
               "pass, mask/NNNNNN.png (the pose network's mask, flow-grid size)");
  run.add_flag("--save-depth", o.save_depth,
               "write depth/NNNNNN.npy (MiDaS inverse depth of frame t, 448 x Wm float32) and a colour PNG per pair "
               "(needs --midas-weights)");
  run.add_flag("--save-vcn", o.save_vcn,
               "write vcn/NNNNNN.npz per pair: the segmentation network's second flow (2 x H/4 x W/4, quarter-resolution "
               "pixels), its out-of-range logit (H/4 x W/4), the depth change and its uncertainty (H x W), H x W the "
               "segmentation input size (needs --seg-weights)");
  run.add_option("--gt", o.gt, "ground-truth poses: evaluate (ATE, RPE, KITTI) and plot");
  run.add_option("--gt-format", o.gt_format, "ground-truth format: tartanair, kitti, airdos, tum")
      ->capture_default_str()
      ->check(CLI::IsMember({"tartanair", "kitti", "airdos", "tum"}))
      ->each([&o](const std::string&) { o.gt_format_given = true; });
  run.add_option("--timestamps", o.timestamps,
                 "times of the TUM files, one per frame: the first column of each line, up to a blank or comma ('#' "
                 "comments skipped; KITTI times.txt, TUM rgb.txt, EuRoC data.csv); default: a video's frame rate, "
                 "else the frame index");
  run.add_option("--timestamps-unit", o.timestamps_unit, "unit of --timestamps: s, ms, us or ns (EuRoC); written in s")
      ->capture_default_str()
      ->check(CLI::IsMember({"s", "ms", "us", "ns"}))
      ->each([&o](const std::string&) { o.timestamps_unit_given = true; });
  run.add_flag("--camera-frame", o.camera_frame,
               "also write trajectory_camera.txt and trajectory_camera_tum.txt: the poses in the camera frame (x "
               "right, y down, z forward) beside the NED ones");
  run.add_option("--max-frames", o.max_frames, "stop after this many frames (0: all)")->check(CLI::NonNegativeNumber);
  run.add_flag("--profile", o.profile, "per-stage device timings, the costliest dispatches and the time per shader");
  run.add_flag("--fp16", o.fp16,
               "store every tensor as fp16 (arithmetic stays fp32): half the memory and bandwidth, for GPUs; "
               "needs 16-bit storage buffers; the VCN of --save-vcn stays fp32");
  run.add_flag("--verbose", o.verbose, "print the chosen device and the memory plan");
  run.add_flag("--quiet", o.quiet, "no progress line");
  run.add_option("--device", o.device, "Vulkan device index or name substring (default: $DYTANVO_DEVICE, else the best)");
}

int list_devices() {
  try {
    dytanvo::rt::Context ctx({.verbose = true, .cache_dir = "none"});
    std::printf("%s (%s, %s)\n", ctx.info().name.c_str(), ctx.info().type.c_str(), ctx.info().driver.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dytanvo: %s\n", e.what());
    return 1;
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"DytanVO visual odometry on Vulkan"};
  app.require_subcommand(1);
  RunOptions options;
  auto* run = app.add_subcommand("run", "estimate the trajectory of an image sequence");
  add_run_options(*run, options);
  auto* devices = app.add_subcommand("devices", "show the Vulkan device that would be used");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version are successes; every other parse failure is a usage error (2).
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  if (devices->parsed()) return list_devices();
  return dytanvo::app::run(options);
}
