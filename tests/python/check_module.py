"""`import dytanvo` (python/dytanvo_module.cpp) against the `dytanvo` command on the same frames
and checkpoints: identical motions, trajectory, flow, masks, mask probabilities and depth, one
pass (the n448 fixture's vonet) and the two-pass loop (its flownet/posenet with the VCN and MiDaS
fixtures); frames read in place whatever their row stride; reset() starts the sequence over;
misuse raises dytanvo.ConfigurationError, a failing file dytanvo.Error, each naming what is wrong.

Usage: check_module.py MODULE_DIR DYTANVO_BINARY N448_DIR VCN_DIR MIDAS_DIR WORK_DIR"""
import glob
import json
import os
import shutil
import subprocess
import sys

import cv2
import numpy as np

failures = []


def check(condition, message):
    print(("ok   " if condition else "FAIL ") + message)
    if not condition:
        failures.append(message)


def motion_lines(results):
    return "".join("%.9g %.9g %.9g %.9g %.9g %.9g\n" % tuple(float(v) for v in r["motion"])
                   for r in results if r["has_motion"])


def run_command(binary, args, out):
    shutil.rmtree(out, ignore_errors=True)
    p = subprocess.run([binary, "run", "--quiet", "--out", out] + args, capture_output=True, text=True,
                       env=dict(os.environ, DYTANVO_VALIDATION="1"))
    check(p.returncode == 0 and "[vulkan validation]" not in p.stderr,
          "the command runs %s (exit %d)%s" % (" ".join(args[-6:]), p.returncode,
                                               "" if p.returncode == 0 else "\n" + p.stderr[-2000:]))
    return p.returncode == 0


def raises(kind, needle, f):
    try:
        f()
    except kind as e:
        return needle in str(e), str(e)
    except Exception as e:  # noqa: BLE001 - the wrong kind is a failure, reported
        return False, "%s: %s" % (type(e).__name__, e)
    return False, "nothing raised"


def check_one_pass(dytanvo, binary, n448, frames, intr, work):
    vonet = os.path.join(n448, "vonet.safetensors")
    odo = dytanvo.Odometry(dytanvo.Intrinsics(*intr), vo_weights=vonet, flow=True, mask=True, validation=True)
    check(odo.iterations == 1 and odo.device != "", "Odometry at one pass on %s" % odo.device)
    results = [odo.track(f) for f in frames]
    check(not results[0]["has_motion"] and results[0]["motion"] is None and results[1]["has_motion"],
          "the first frame has no motion, the second has")
    out = os.path.join(work, "one_pass")
    args = ["--images", os.path.join(n448, "frames"), "--intrinsics", "%r,%r,%r,%r" % intr, "--vo-weights", vonet,
            "--save-flow", "--save-mask"]
    if not run_command(binary, args, out):
        return
    want = open(os.path.join(out, "motions.txt")).read()
    got = motion_lines(results)
    check(got == want, "one pass: the module's motions equal motions.txt:\n%s%s" % (got, want))
    traj = np.loadtxt(os.path.join(out, "trajectory.txt"), ndmin=2)
    check(np.array_equal(odo.trajectory(), traj), "one pass: trajectory() equals trajectory.txt")
    check(np.array_equal(np.stack([r["pose"] for r in results]), traj), "one pass: every result's pose is its row")
    flow = results[1]["flow"]
    check(flow is not None and np.array_equal(flow, np.load(os.path.join(out, "flow", "000000.npy"))),
          "one pass: flow equals flow/000000.npy")
    check(flow is not None and not flow.flags.owndata, "one pass: the flow is handed over without a copy")
    png = cv2.imread(os.path.join(out, "mask", "000000.png"), cv2.IMREAD_GRAYSCALE)
    mask = results[1]["mask"]
    check(mask is not None and np.array_equal((mask > 0).astype(np.uint8) * 255, png),
          "one pass: mask equals mask/000000.png")

    # reset() starts over (the cow masks from the seed again); a frame inside a wider buffer (row
    # stride != width * 3) and a channel-reversed view (copied once) give what their copies give.
    odo.reset()
    check(odo.frames == 0, "reset() empties the trajectory")
    padded = [np.zeros((f.shape[0], f.shape[1] + 7, 3), np.uint8) for f in frames]
    for p, f in zip(padded, frames):
        p[:, :f.shape[1]] = f
    again = [odo.track(p[:, :f.shape[1]]) for p, f in zip(padded, frames)]
    check(odo.validation_messages == 0, "one pass: no validation message")
    check(motion_lines(again) == want, "after reset(), frames with a row stride of width + 7 pixels give the same motions")
    odo.reset()
    reversed_views = [np.ascontiguousarray(f[:, :, ::-1])[:, :, ::-1] for f in frames]
    check(motion_lines([odo.track(v) for v in reversed_views]) == want,
          "frames given as negative-stride channel views give the same motions")

    ok, what = raises(dytanvo.ConfigurationError, "uint8", lambda: odo.track(frames[0].astype(np.float32)))
    check(ok, "a float frame is refused naming the expected dtype: " + what)
    ok, what = raises(dytanvo.ConfigurationError, "the sequence's frames are", lambda: odo.track(frames[0][:200]))
    check(ok, "a frame of another size is refused naming both sizes: " + what)
    ok, what = raises(dytanvo.ConfigurationError, "--midas-weights",
                      lambda: dytanvo.Odometry(dytanvo.Intrinsics(*intr), vo_weights=vonet, iterations=2))
    check(ok, "iterations=2 without the segmentation weights names what is missing: " + what)
    missing = os.path.join(work, "missing.safetensors")
    ok, what = raises(dytanvo.Error, "missing.safetensors",
                      lambda: dytanvo.Odometry(dytanvo.Intrinsics(*intr), vo_weights=missing))
    check(ok, "a missing checkpoint raises dytanvo.Error naming it: " + what)
    ok, what = raises(dytanvo.ConfigurationError, "principal point",
                      lambda: dytanvo.Odometry(dytanvo.Intrinsics(intr[0], intr[1], 1e4, intr[3]),
                                               vo_weights=vonet).track(frames[0]))
    check(ok, "intrinsics that do not fit the frame are refused: " + what)


def check_loop(dytanvo, binary, n448, vcn, midas, frames, intr, work):
    weights = dict(flow_weights=os.path.join(n448, "flownet.pkl"), pose_weights=os.path.join(n448, "posenet.pkl"),
                   seg_weights=os.path.join(vcn, "segnet-sf.pth"), midas_weights=os.path.join(midas, "midas.pt"))
    odo = dytanvo.Odometry(dytanvo.Intrinsics(*intr), mask=True, depth=True, validation=True, **weights)
    check(odo.iterations == 2, "with the segmentation weights the loop runs 2 passes")
    results = [odo.track(f) for f in frames]
    out = os.path.join(work, "loop")
    args = ["--images", os.path.join(n448, "frames"), "--intrinsics", "%r,%r,%r,%r" % intr, "--flow-weights",
            weights["flow_weights"], "--pose-weights", weights["pose_weights"], "--seg-weights",
            weights["seg_weights"], "--midas-weights", weights["midas_weights"], "--save-mask", "--save-depth"]
    if not run_command(binary, args, out):
        return
    want = open(os.path.join(out, "motions.txt")).read()
    check(motion_lines(results) == want, "loop: the module's motions equal motions.txt")
    check(odo.validation_messages == 0, "loop: no validation message")
    r = results[1]
    check(r["pass_motions"].shape == (2, 6) and np.array_equal(r["pass_motions"][-1], r["motion"]),
          "loop: two pass motions, the last is the motion")
    probs = np.load(os.path.join(out, "mask", "000000_iter1_prob.npy"))
    check(r["mask_probabilities"] is not None and np.array_equal(r["mask_probabilities"][0], probs),
          "loop: mask_probabilities[0] equals mask/000000_iter1_prob.npy")
    png = cv2.imread(os.path.join(out, "mask", "000000.png"), cv2.IMREAD_GRAYSCALE)
    check(r["mask"] is not None and r["mask"].shape == png.shape
          and np.array_equal((r["mask"] > 0).astype(np.uint8) * 255, png), "loop: mask equals mask/000000.png")
    depth = np.load(os.path.join(out, "depth", "000000.npy"))
    check(r["depth"] is not None and np.array_equal(r["depth"], depth), "loop: depth equals depth/000000.npy")


def main():
    module_dir, binary, n448, vcn, midas, work = sys.argv[1:7]
    sys.path.insert(0, module_dir)
    import dytanvo  # noqa: E402
    check(os.path.dirname(dytanvo.__file__) == os.path.abspath(module_dir), "import dytanvo from " + dytanvo.__file__)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    meta = json.load(open(os.path.join(n448, "fixture.json")))
    k = meta["intrinsics_raw"]
    intr = (float(k["fx"]), float(k["fy"]), float(k["cx"]), float(k["cy"]))
    frames = [cv2.imread(p) for p in sorted(glob.glob(os.path.join(n448, "frames", "*.png")))]
    check_one_pass(dytanvo, binary, n448, frames, intr, work)
    check_loop(dytanvo, binary, n448, vcn, midas, frames, intr, work)
    print("%d failure(s)" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
