"""End-to-end check of `dytanvo run` against the PyTorch reference (tests/reference) on the
network fixtures: the legacy-format bare-key flownet.pkl and the zip-format `module.` posenet.pkl
must reproduce the reference motion and flow; the combined vonet file must give the same result;
--fp16 must stay within fp16's accuracy; --profile must report per-pair medians;
bad input must fail with a clear message and a non-zero exit; SIGINT / SIGTERM must stop the run
after the pair in progress with everything computed so far written; the KITTI, camera-frame and
timestamped trajectory files must hold the NED trajectory re-expressed and the frames' times.

Usage: check_run.py DYTANVO_BINARY FIXTURE_DIR WORK_DIR"""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reference"))
from safetensors_io import load_file, save_file  # noqa: E402

failures = []
passes = []


def check(condition, message):
    print(("ok   " if condition else "FAIL ") + message)
    (passes if condition else failures).append(message)


def no_validation_message(log, what):
    """Every run has the Khronos validation layer on (main sets DYTANVO_VALIDATION): a message fails."""
    if "[vulkan validation]" in log:
        check(False, "%s: no validation message: %s" % (what, log[log.index("[vulkan validation]"):][:400]))


def run(binary, args):
    p = subprocess.run([binary, "run", "--quiet"] + args, capture_output=True, text=True)
    no_validation_message(p.stdout + p.stderr, " ".join(args)[:120])
    return p.returncode, p.stdout + p.stderr


def main():
    binary, fixture, work = sys.argv[1:4]
    os.environ["DYTANVO_VALIDATION"] = "1"  # inherited by every run
    meta = json.load(open(os.path.join(fixture, "fixture.json")))
    ref = load_file(os.path.join(fixture, "intermediates_pose.safetensors"))
    want_motion = np.asarray(meta["motion"], dtype=np.float64)
    want_flow = ref["flow_out_x20"][0].transpose(1, 2, 0)  # h x w x 2
    k = meta["intrinsics_raw"]
    intr = "%g,%g,%g,%g" % (k["fx"], k["fy"], k["cx"], k["cy"])
    frames = os.path.join(fixture, "frames")
    out = os.path.join(work, "run_pkl")
    code, log = run(binary, ["--images", frames, "--intrinsics", intr, "--flow-weights",
                             os.path.join(fixture, "flownet.pkl"), "--pose-weights",
                             os.path.join(fixture, "posenet.pkl"), "--iterations", "1", "--init-mask", "none",
                             "--out", out, "--save-flow", "--save-mask"])
    check(code == 0, "dytanvo run exits 0 with flownet.pkl (legacy) + posenet.pkl (zip, module.)\n" + log)
    if code != 0:
        return
    motion = np.loadtxt(os.path.join(out, "motions.txt"), ndmin=2)
    check(motion.shape == (1, 6), "motions.txt has one line of 6 numbers")
    rel = np.abs(motion[0] - want_motion) / np.abs(want_motion).max()
    check(rel.max() < 1e-4, "motion matches the reference: max error %.2e of max|motion| (bound 1e-4)" % rel.max())
    flow = np.load(os.path.join(out, "flow", "000000.npy"))
    check(flow.shape == want_flow.shape and flow.dtype == np.float32, "flow npy is h x w x 2 float32 %s" % (flow.shape,))
    err = np.abs(flow - want_flow)
    check(np.percentile(err, 99) < 2e-3, "flow 99th percentile error %.2e px (bound 2e-3), max %.2e px"
          % (np.percentile(err, 99), err.max()))
    for name, cols in (("trajectory.txt", 7), ("trajectory_tum.txt", 8)):
        t = np.loadtxt(os.path.join(out, name), ndmin=2)
        check(t.shape == (2, cols), "%s has 2 poses of %d columns" % (name, cols))
    check(os.path.exists(os.path.join(out, "flow", "000000.png")), "flow colour PNG written")
    check(os.path.exists(os.path.join(out, "mask", "000000.png")), "mask PNG written")

    combined = os.path.join(work, "run_vonet")
    code, log = run(binary, ["--images", frames, "--intrinsics", intr, "--vo-weights",
                             os.path.join(fixture, "vonet.safetensors"), "--init-mask", "none", "--out", combined])
    check(code == 0, "dytanvo run exits 0 with the combined vonet.safetensors\n" + log)
    if code == 0:
        same = np.loadtxt(os.path.join(combined, "motions.txt"), ndmin=2)
        check(np.array_equal(same, motion), "combined weights give the identical motion")

    # fp16 storage: the same run, within fp16's accuracy of the reference (the network parity
    # tests measured 0.065-0.14 % on the raw pose; the bound leaves margin).
    half = os.path.join(work, "run_fp16")
    code, log = run(binary, ["--images", frames, "--intrinsics", intr, "--vo-weights",
                             os.path.join(fixture, "vonet.safetensors"), "--init-mask", "none", "--fp16",
                             "--out", half])
    check(code == 0, "dytanvo run --fp16 exits 0\n" + log)
    if code == 0:
        m16 = np.loadtxt(os.path.join(half, "motions.txt"), ndmin=2)
        rel16 = np.abs(m16[0] - want_motion) / np.abs(want_motion).max()
        check(rel16.max() < 1e-2, "--fp16 motion within %.2e of max|motion| of the reference (bound 1e-2)" % rel16.max())

    check_profile(binary, fixture, frames, intr, work)
    check_feature_reuse(binary, fixture, frames, intr, work)
    for sig, name in ((signal.SIGINT, "SIGINT"), (signal.SIGTERM, "SIGTERM")):
        check_interrupt(binary, fixture, frames, intr, work, sig, name)

    bad = os.path.join(work, "bad")
    cases = [
        (["--flow-weights", os.path.join(fixture, "missing.pkl"), "--pose-weights",
          os.path.join(fixture, "posenet.pkl")], "missing.pkl"),
        (["--flow-weights", os.path.join(fixture, "posenet.pkl"), "--pose-weights",
          os.path.join(fixture, "posenet.pkl")], "conv1a.0.weight"),
        (["--vo-weights", os.path.join(fixture, "vonet.safetensors"), "--iterations", "2"], "--seg-weights"),
        (["--vo-weights", os.path.join(fixture, "vonet.safetensors"), "--size", "450x640"], "450x640"),
    ]
    for extra, needle in cases:
        code, log = run(binary, ["--images", frames, "--intrinsics", intr, "--out", bad] + extra)
        check(code != 0 and needle in log, "fails clearly (exit %d) naming %r: %s" % (code, needle, log.strip()[:300]))
    # A folder where an option takes a file is a command-line mistake: exit 2, before anything runs.
    vo = ["--vo-weights", os.path.join(fixture, "vonet.safetensors")]
    folders = [(["--vo-weights", fixture], "--vo-weights %s is a folder; expected a checkpoint file" % fixture),
               (vo + ["--gt", fixture], "--gt %s is a folder; expected a text file of poses" % fixture),
               (vo + ["--timestamps", fixture], "--timestamps %s is a folder; expected a text file" % fixture)]
    for extra, needle in folders:
        code, log = run(binary, ["--images", frames, "--intrinsics", intr, "--out", bad] + extra)
        check(code == 2 and needle in log and log.count("\n") == 1,
              "a folder for a file option: one line, exit 2 (exit %d): %s" % (code, log.strip()[:300]))
    code, log = run(binary, ["--images", frames, "--kitti-calib", fixture, "--out", bad] + vo)
    check(code == 2 and "--kitti-calib %s is a folder; expected a KITTI calib.txt file" % fixture in log,
          "--kitti-calib FOLDER: exit 2 (exit %d): %s" % (code, log.strip()[:300]))
    code, log = run(binary, ["--images", os.path.join(work, "no_such_dir"), "--intrinsics", intr, "--vo-weights",
                             os.path.join(fixture, "vonet.safetensors"), "--out", bad])
    check(code != 0 and "no_such_dir" in log, "missing frame folder fails naming it: " + log.strip()[:200])
    check_refusals(binary, fixture, frames, intr, work)
    check_damaged_inputs(binary, fixture, frames, intr, work)
    check_full_disk(binary, fixture, frames, intr, work)


def noise_lines(log):
    """Lines that are not the command's own (libpng, FFmpeg, GStreamer or OpenCV talking)."""
    return [l for l in log.splitlines() if l.strip() and not l.startswith("dytanvo:")]


def check_damaged_inputs(binary, fixture, frames, intr, work):
    """Files that are not what their name says: a PNG cut in half, a PNG header claiming 10^10
    pixels, a text file given as a video, a cut video. Each is one clear line naming the file
    (exit 1), no library noise on the terminal, and what was computed before it is kept."""
    import cv2
    vo = ["--vo-weights", os.path.join(fixture, "vonet.safetensors"), "--init-mask", "none"]
    first = cv2.imread(os.path.join(frames, "000000.png"))
    png = cv2.imencode(".png", first)[1].tobytes()
    huge = bytearray(png)
    huge[16:24] = (100000).to_bytes(4, "big") * 2
    cases = {"cut_png": (png, png[:len(png) // 2], "(libpng error: Read Error)"),
             "huge_png": (bytes(huge), png, "its header claims 100000x100000 pixels")}
    for name, (frame0, frame1, needle) in cases.items():
        folder = os.path.join(work, name)
        os.makedirs(folder, exist_ok=True)
        for i, data in enumerate((frame0, frame1)):
            with open(os.path.join(folder, "%06d.png" % i), "wb") as f:
                f.write(data)
        out = os.path.join(work, name + "_out")
        code, log = run(binary, ["--images", folder, "--intrinsics", intr, "--out", out] + vo)
        noise = noise_lines(log)
        check(code == 1 and needle in log and not noise,
              "%s: one clear error, no library noise (exit %d): %s" % (name, code, log.strip()[:300]))
    text = os.path.join(work, "notes.mp4")
    with open(text, "w") as f:
        f.write("these are my notes, not a video\n")
    code, log = run(binary, ["--images", text, "--intrinsics", intr, "--out", os.path.join(work, "text_out")] + vo)
    noise = noise_lines(log)
    check(code == 1 and "cannot open video '%s' (moov atom not found)" % text in log and not noise
          and log.count("\n") <= 1,
          "a text file given as a video: one line, no FFmpeg/GStreamer noise (exit %d): %s" % (code, log.strip()[:300]))

    video = os.path.join(work, "twelve.avi")
    writer = cv2.VideoWriter(video, cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*"MJPG"), 10,
                             (first.shape[1], first.shape[0]))
    second = cv2.imread(os.path.join(frames, "000001.png"))
    for i in range(12):
        writer.write(first if i % 2 == 0 else second)
    writer.release()
    cut = os.path.join(work, "cut.avi")
    with open(video, "rb") as f, open(cut, "wb") as g:
        data = f.read()
        g.write(data[:len(data) // 2])
    out = os.path.join(work, "cut_video_out")
    code, log = run(binary, ["--images", cut, "--intrinsics", intr, "--out", out] + vo)
    m = re.search(r"ended after (\d+) of the 12 frames its header announces", log)
    kept = open(os.path.join(out, "motions.txt")).read().count("\n") if os.path.exists(os.path.join(out, "motions.txt")) else -1
    traj = os.path.join(out, "trajectory.txt")
    noise = noise_lines(log)
    check(code == 1 and m is not None and kept == int(m.group(1)) - 1 and os.path.exists(traj) and not noise,
          "a cut video: the run stops naming the frame counts, its %d motions and trajectory kept, no noise "
          "(exit %d): %s" % (kept, code, log.strip()[:300]))


def check_full_disk(binary, fixture, frames, intr, work):
    """A full disk while writing, simulated by a 64 KiB file-size limit (RLIMIT_FSIZE, SIGXFSZ
    ignored, so that writes fail with EFBIG as they would with ENOSPC): the 143 KiB flow file
    cannot be written, so the run stops naming it (exit 1) with motions.txt intact."""
    import resource

    def small_disk():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (65536, 65536))

    out = os.path.join(work, "full_disk")
    p = subprocess.run([binary, "run", "--quiet", "--images", frames, "--intrinsics", intr, "--vo-weights",
                        os.path.join(fixture, "vonet.safetensors"), "--init-mask", "none", "--save-flow",
                        "--out", out], capture_output=True, text=True, preexec_fn=small_disk)
    log = p.stdout + p.stderr
    motions = os.path.join(out, "motions.txt")
    lines = open(motions).read().splitlines() if os.path.exists(motions) else []
    check(p.returncode == 1 and "cannot write '%s'" % os.path.join(out, "flow", "000000.npy") in log
          and len(lines) == 1 and len(lines[0].split()) == 6,
          "a full disk stops the run naming the file, motions.txt intact (exit %d): %s" % (p.returncode, log.strip()[:300]))


def check_refusals(binary, fixture, frames, intr, work):
    """Options given but unusable are errors (exit 2) or named warnings; a file of another network
    is named as such; a non-finite motion stops the run naming the pair and is not written."""
    vo = ["--vo-weights", os.path.join(fixture, "vonet.safetensors")]
    out = os.path.join(work, "refused")
    code, log = run(binary, ["--images", frames, "--intrinsics", intr, "--out", out, "--gt-format", "kitti"] + vo)
    check(code == 2 and "--gt-format kitti is given without --gt" in log, "--gt-format without --gt: " + log.strip())
    code, log = run(binary, ["--images", frames, "--intrinsics", "", "--out", out] + vo)
    check(code == 2 and "--intrinsics is empty" in log, "an empty --intrinsics: " + log.strip())
    code, log = run(binary, ["--images", frames, "--intrinsics", intr, "--out", out, "--flow-weights",
                             os.path.join(fixture, "posenet.pkl"), "--pose-weights", os.path.join(fixture, "posenet.pkl")])
    check(code != 0 and "this is a pose-network file" in log.splitlines()[0],
          "a pose-network file as --flow-weights is named as such first: " + log.splitlines()[0][:200])
    code, log = run(binary, ["--images", frames, "--intrinsics", intr, "--out", out, "--pose-weights",
                             os.path.join(fixture, "vonet.safetensors"), "--flow-weights",
                             os.path.join(fixture, "flownet.pkl")])
    check(code != 0 and "--vo-weights" in log.splitlines()[0], "a vonet file as --pose-weights says to use --vo-weights: "
          + log.splitlines()[0][:200])
    code, log = run(binary, ["--images", frames, "--intrinsics", intr, "--out", out, "--seg-weights",
                             os.path.join(fixture, "missing.pth"), "--init-mask", "none"] + vo)
    check(code == 0 and "--seg-weights is unused at --iterations 1" in log, "--seg-weights at one iteration is a named "
          "warning: " + log.strip()[:200])
    check_up_front(binary, fixture, frames, intr, work, vo)
    check_trajectory_files(binary, frames, intr, work, vo)
    # A reused --out: the earlier run's results go, the user's own files stay.
    reused = os.path.join(work, "reused_out")
    three = os.path.join(work, "three_frames")
    os.makedirs(three, exist_ok=True)
    for i, f in enumerate([0, 1, 0]):
        shutil.copy(os.path.join(frames, "%06d.png" % f), os.path.join(three, "%06d.png" % i))
    first = run(binary, ["--images", three, "--intrinsics", intr, "--out", reused, "--save-flow", "--save-mask",
                         "--init-mask", "none", "--camera-frame"] + vo)[0]
    with open(os.path.join(reused, "notes.txt"), "w") as f:
        f.write("mine\n")
    second = run(binary, ["--images", frames, "--intrinsics", intr, "--out", reused, "--save-flow",
                          "--init-mask", "none"] + vo)[0]
    left = sorted(os.listdir(os.path.join(reused, "flow"))) + sorted(os.listdir(os.path.join(reused, "mask")))
    lines = open(os.path.join(reused, "motions.txt")).read().splitlines()
    stale = [f for f in ("trajectory_camera.txt", "trajectory_camera_tum.txt") if os.path.exists(os.path.join(reused, f))]
    kitti = os.path.join(reused, "trajectory_kitti.txt")
    kitti_lines = open(kitti).read().count("\n") if os.path.exists(kitti) else 0
    check(first == 0 and second == 0 and left == ["000000.npy", "000000.png"] and len(lines) == 1 and not stale
          and kitti_lines == 2 and os.path.exists(os.path.join(reused, "notes.txt")),
          "a reused --out holds only the new run's results beside the user's files: %s, %d motion lines, %d KITTI "
          "poses, stale %s" % (left, len(lines), kitti_lines, stale))
    # Pose weights scaled until the activations overflow: the motion is not finite.
    tensors = load_file(os.path.join(fixture, "posenet.safetensors"))
    huge = {k: v * np.float32(1e12) if v.ndim > 1 else v for k, v in tensors.items()}
    huge_path = os.path.join(work, "posenet_huge.safetensors")
    save_file(huge, huge_path)
    nan_out = os.path.join(work, "nonfinite")
    code, log = run(binary, ["--images", frames, "--intrinsics", intr, "--out", nan_out, "--init-mask", "none",
                             "--flow-weights", os.path.join(fixture, "flownet.pkl"), "--pose-weights", huge_path])
    motions = open(os.path.join(nan_out, "motions.txt")).read() if os.path.exists(os.path.join(nan_out, "motions.txt")) else None
    check(code == 1 and "pair 0 gave a non-finite motion" in log and motions is not None and "nan" not in motions.lower()
          and "inf" not in motions.lower(), "a non-finite motion stops the run naming the pair, nothing non-finite "
          "written (exit %d): %s" % (code, log.strip()[:300]))


def check_up_front(binary, fixture, frames, intr, work, vo):
    """Mistakes found before any device work (the --out folder is not even created): intrinsics
    that do not fit the frame or overflow float32, a ground truth of the wrong length; and a run
    with no frame pair is an error."""
    fx, fy, cx, cy = (float(v) for v in intr.split(","))
    out = os.path.join(work, "up_front")
    for bad, needle in (("%g,%g,%g,%g" % (fx, fy, 50 * cx, cy), "principal point is outside"),
                        ("1e300,%g,%g,%g" % (fy, cx, cy), "finite and > 0 in float32")):
        shutil.rmtree(out, ignore_errors=True)
        code, log = run(binary, ["--images", frames, "--intrinsics", bad, "--out", out] + vo)
        check(code == 2 and needle in log and not os.path.exists(out),
              "--intrinsics %s is refused up front (exit %d): %s" % (bad, code, log.strip()[:200]))
    gt = os.path.join(work, "gt_five.txt")
    with open(gt, "w") as f:
        f.write("0 0 0 0 0 0 1\n" * 5)
    shutil.rmtree(out, ignore_errors=True)
    code, log = run(binary, ["--images", frames, "--intrinsics", intr, "--out", out, "--gt", gt] + vo)
    check(code == 2 and "has 5 poses, but the run has 2 frames" in log and not os.path.exists(out),
          "a ground truth of the wrong length is refused before the run (exit %d): %s" % (code, log.strip()[:200]))
    mixed = os.path.join(work, "mixed_case")
    os.makedirs(mixed, exist_ok=True)
    for name, src in (("000000.png", 0), ("000001.png", 1), ("000002.PNG", 0)):
        shutil.copy(os.path.join(frames, "%06d.png" % src), os.path.join(mixed, name))
    code, log = run(binary, ["--images", mixed, "--intrinsics", intr, "--out", out, "--init-mask", "none"] + vo)
    check(code == 0 and "skipped for an upper-case extension" in log and "000002.PNG" in log,
          "an upper-case extension is skipped as the reference skips it, with a named warning: " + log.strip()[:200])
    single = os.path.join(work, "single_frame")
    os.makedirs(single, exist_ok=True)
    shutil.copy(os.path.join(frames, "000000.png"), os.path.join(single, "000000.png"))
    code, log = run(binary, ["--images", single, "--intrinsics", intr, "--out", out] + vo)
    check(code == 1 and "no frame pair" in log, "one frame is an error, not exit 0 (exit %d): %s" % (code, log.strip()[:200]))


# The NED (TartanAir) body axes from the camera's: x forward = camera z, y right = camera x,
# z down = camera y (kitti2tartan conjugates with it).
CAMERA_TO_NED = np.array([[0, 0, 1, 0], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1]], dtype=np.float64)


def quat_to_matrix(q):
    x, y, z, w = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def pose_matrices(rows):
    """4x4 matrices of `tx ty tz qx qy qz qw` rows."""
    out = []
    for r in rows:
        T = np.eye(4)
        T[:3, :3] = quat_to_matrix(r[3:7])
        T[:3, 3] = r[:3]
        out.append(T)
    return np.array(out)


def check_trajectory_files(binary, frames, intr, work, vo):
    """trajectory_kitti.txt read back with kitti2tartan gives trajectory.txt; the --camera-frame files
    are NumPy's tartan2kitti of it; --timestamps (first column, comments, extra columns, a unit) are
    the TUM files' times, cut to the frames a --max-frames run has; a video's frame rate times its
    frames; wrong counts and a unit alone are refused up front (exit 2, --out not created)."""
    three = os.path.join(work, "timed_frames")
    os.makedirs(three, exist_ok=True)
    for i, f in enumerate([0, 1, 0]):
        shutil.copy(os.path.join(frames, "%06d.png" % f), os.path.join(three, "%06d.png" % i))
    times_ms = ["1305031102175.304", "1305031102211.5", "1305031102243"]
    times = os.path.join(work, "rgb_ms.txt")
    with open(times, "w") as f:
        f.write("# timestamp filename\n\n" + "".join("%s rgb/%d.png\n" % (t, i) for i, t in enumerate(times_ms)))
    want_t = np.array([float(t) / 1e3 for t in times_ms])
    out = os.path.join(work, "timed")
    code, log = run(binary, ["--images", three, "--intrinsics", intr, "--out", out, "--init-mask", "none",
                             "--camera-frame", "--timestamps", times, "--timestamps-unit", "ms"] + vo)
    check(code == 0, "--camera-frame --timestamps rgb.txt --timestamps-unit ms exits 0\n" + log)
    if code != 0:
        return
    def load(name):  # an empty table for a missing file, so that the checks below fail instead
        path = os.path.join(out, name)
        return np.loadtxt(path, ndmin=2) if os.path.exists(path) else np.zeros((0, 0))
    ned, kitti = pose_matrices(load("trajectory.txt")), load("trajectory_kitti.txt")
    check(kitti.shape == (3, 12), "trajectory_kitti.txt has 3 poses of 12 values: %s" % (kitti.shape,))
    if kitti.shape == (3, 12):
        camera = np.array([np.vstack([k.reshape(3, 4), [0, 0, 0, 1]]) for k in kitti])
        back = CAMERA_TO_NED @ camera @ CAMERA_TO_NED.T
        check(np.abs(back - ned).max() < 1e-9 and np.abs(ned[1, :3, 3]).max() > 1e-3,
              "trajectory_kitti.txt through kitti2tartan is trajectory.txt: max error %.1e" % np.abs(back - ned).max())
    want_camera = CAMERA_TO_NED.T @ ned @ CAMERA_TO_NED
    cam, cam_tum = load("trajectory_camera.txt"), load("trajectory_camera_tum.txt")
    err = np.abs(pose_matrices(cam) - want_camera).max() if cam.shape == (3, 7) else np.inf
    check(err < 1e-9, "trajectory_camera.txt is NumPy's tartan2kitti of trajectory.txt: max error %.1e" % err)
    check(cam_tum.shape == (3, 8) and np.array_equal(cam_tum[:, 1:], cam),
          "trajectory_camera_tum.txt holds trajectory_camera.txt's poses")
    tum = load("trajectory_tum.txt")
    check(tum.shape == (3, 8) and np.array_equal(tum[:, 0], want_t) and np.array_equal(cam_tum[:, 0], want_t),
          "both TUM files carry the --timestamps in seconds: %s" % " ".join("%.6f" % t for t in tum[:, :1].ravel()))
    plain = os.path.join(work, "run_reuse_010", "trajectory.txt")  # check_feature_reuse's run of these frames
    check(os.path.exists(plain) and open(os.path.join(out, "trajectory.txt")).read() == open(plain).read(),
          "trajectory.txt is the same with the new options as without them")

    short = os.path.join(work, "timed_short")
    code, log = run(binary, ["--images", three, "--intrinsics", intr, "--out", short, "--init-mask", "none",
                             "--max-frames", "2", "--timestamps", times, "--timestamps-unit", "ms"] + vo)
    got = np.loadtxt(os.path.join(short, "trajectory_tum.txt"), ndmin=2)[:, 0] if code == 0 else None
    check(code == 0 and got is not None and np.array_equal(got, want_t[:2]),
          "--max-frames 2 writes the first 2 timestamps: %s\n%s" % (got, log.strip()[:300]))
    check_timestamps_refused(binary, three, intr, work, vo)
    check_video_times(binary, frames, intr, work, vo)


def check_timestamps_refused(binary, three, intr, work, vo):
    out = os.path.join(work, "timed_refused")
    five = os.path.join(work, "times_five.txt")
    with open(five, "w") as f:
        f.write("".join("%d\n" % i for i in range(5)))
    bad = os.path.join(work, "times_bad.txt")
    with open(bad, "w") as f:
        f.write("# t\n0.0\n0.1 a.png\nrgb/2.png 0.2\n")
    cases = ((["--timestamps", five], "--timestamps %s: has 5 timestamps, but the run has 3 frames" % five),
             (["--timestamps", bad], "times_bad.txt:4: 'rgb/2.png' is not a number"),
             (["--timestamps-unit", "ms"], "--timestamps-unit ms is given without --timestamps FILE"))
    for extra, needle in cases:
        shutil.rmtree(out, ignore_errors=True)
        code, log = run(binary, ["--images", three, "--intrinsics", intr, "--out", out] + extra + vo)
        check(code == 2 and needle in log and not os.path.exists(out),
              "%s is refused before any work (exit %d): %s" % (" ".join(extra), code, log.strip()[:300]))


def check_video_times(binary, frames, intr, work, vo):
    """A video's TUM times are frame index / its frame rate (7.5 fps: no integer rounding)."""
    import cv2
    video = os.path.join(work, "clip.avi")
    pictures = [cv2.imread(os.path.join(frames, "%06d.png" % f)) for f in (0, 1, 0)]
    writer = cv2.VideoWriter(video, cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*"MJPG"), 7.5,
                             (pictures[0].shape[1], pictures[0].shape[0]))
    check(writer.isOpened(), "OpenCV writes an MJPEG video through FFmpeg")
    for picture in pictures:
        writer.write(picture)
    writer.release()
    out = os.path.join(work, "video_times")
    code, log = run(binary, ["--images", video, "--intrinsics", intr, "--out", out, "--init-mask", "none"] + vo)
    got = np.loadtxt(os.path.join(out, "trajectory_tum.txt"), ndmin=2)[:, 0] if code == 0 else None
    check(code == 0 and got is not None and np.array_equal(got, np.arange(3) / 7.5),
          "a video's TUM times are index / 7.5 fps: %s\n%s" % (got, log.strip()[:300]))
    two = os.path.join(work, "times_two.txt")
    with open(two, "w") as f:
        f.write("0\n1\n")
    code, log = run(binary, ["--images", video, "--intrinsics", intr, "--out", out, "--init-mask", "none",
                             "--timestamps", two] + vo)
    kitti = os.path.join(out, "trajectory_kitti.txt")
    check(code == 2 and "has 2 timestamps, but the run has 3 frames" in log and os.path.exists(kitti)
          and not os.path.exists(os.path.join(out, "trajectory_tum.txt")),
          "a video longer than its --timestamps: the other trajectories written, the TUM ones refused (exit %d): %s"
          % (code, log.strip()[:300]))


def check_feature_reuse(binary, fixture, frames, intr, work):
    """Each pair reuses the previous frame's pyramid (two pyramids taking turns, one recorded
    matching segment per turn): on frames 0, 1, 0 the second pair (1 -> 0, the other turn) must
    give exactly what a fresh run on frames 1, 0 gives (its first turn)."""
    def sequence(name, order):
        folder = os.path.join(work, name)
        os.makedirs(folder, exist_ok=True)
        for i, f in enumerate(order):
            shutil.copy(os.path.join(frames, "%06d.png" % f), os.path.join(folder, "%06d.png" % i))
        out = os.path.join(work, "run_" + name)
        code, log = run(binary, ["--images", folder, "--intrinsics", intr, "--vo-weights",
                                 os.path.join(fixture, "vonet.safetensors"), "--init-mask", "none", "--save-flow",
                                 "--out", out])
        check(code == 0, "dytanvo run on frames %s exits 0\n%s" % (order, log))
        return out if code == 0 else None
    looped, fresh = sequence("reuse_010", [0, 1, 0]), sequence("reuse_10", [1, 0])
    if not looped or not fresh:
        return
    motion = np.loadtxt(os.path.join(looped, "motions.txt"), ndmin=2)
    alone = np.loadtxt(os.path.join(fresh, "motions.txt"), ndmin=2)
    check(motion.shape == (2, 6) and np.array_equal(motion[1], alone[0]),
          "the second pair on the reused pyramid gives the motion of a fresh run: %s vs %s" % (motion[-1], alone[0]))
    same_flow = np.array_equal(np.load(os.path.join(looped, "flow", "000001.npy")),
                               np.load(os.path.join(fresh, "flow", "000000.npy")))
    check(same_flow, "the second pair's flow equals a fresh run's")


def check_interrupt(binary, fixture, frames, intr, work, sig, name):
    """A signal part-way through a 40-frame run: exit 128 + signal, a message saying so, and the
    motions, trajectories and metrics (against the ground truth's first poses) of the pairs done."""
    looped = os.path.join(work, "interrupt_frames")
    os.makedirs(looped, exist_ok=True)
    for i in range(40):
        shutil.copy(os.path.join(frames, "%06d.png" % (i % 2)), os.path.join(looped, "%06d.png" % i))
    gt = os.path.join(work, "interrupt_gt.txt")
    with open(gt, "w") as f:
        for i in range(40):
            f.write("%g %g 0 0 0 0 1\n" % (0.1 * i, 0.01 * i * i))
    out = os.path.join(work, "interrupted_" + name)
    shutil.rmtree(out, ignore_errors=True)
    p = subprocess.Popen([binary, "run", "--quiet", "--images", looped, "--intrinsics", intr, "--vo-weights",
                          os.path.join(fixture, "vonet.safetensors"), "--init-mask", "none", "--gt", gt, "--out", out],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    motions = os.path.join(out, "motions.txt")
    deadline = time.time() + 300
    while time.time() < deadline and p.poll() is None:
        if os.path.exists(motions) and open(motions).read().count("\n") >= 3:
            break
        time.sleep(0.05)
    p.send_signal(sig)
    _, err = p.communicate(timeout=300)
    no_validation_message(err, name + " run")
    lines = open(motions).read().count("\n") if os.path.exists(motions) else 0
    check(p.returncode == 128 + sig, "%s: exit %d (want %d)" % (name, p.returncode, 128 + sig))
    check(("interrupted by " + name) in err, "%s: the message says so: %s" % (name, err.strip()[:300]))
    check(3 <= lines < 39, "%s: stopped part-way with the pairs done kept (%d motions)" % (name, lines))
    for written in ("trajectory.txt", "trajectory_tum.txt", "trajectory_kitti.txt"):
        path = os.path.join(out, written)
        check(os.path.exists(path) and open(path).read().count("\n") == lines + 1,
              "%s: %s holds the %d frames of those pairs" % (name, written, lines + 1))
    check(os.path.exists(os.path.join(out, "metrics.json")), "%s: metrics against the ground truth's first %d poses"
          % (name, lines + 1))


def check_profile(binary, fixture, frames, intr, work):
    """--profile's dispatch table holds per-pair medians: over 3 pairs it adds up to about one pair,
    not to the run (whose first pair also pays for compiling each shader variant)."""
    looped = os.path.join(work, "profile_frames")
    os.makedirs(looped, exist_ok=True)
    for i in range(4):
        shutil.copy(os.path.join(frames, "%06d.png" % (i % 2)), os.path.join(looped, "%06d.png" % i))
    code, log = run(binary, ["--images", looped, "--intrinsics", intr, "--vo-weights",
                             os.path.join(fixture, "vonet.safetensors"), "--init-mask", "none", "--profile",
                             "--out", os.path.join(work, "run_profile")])
    check(code == 0, "dytanvo run --profile exits 0\n" + log)
    wall = re.search(r"^pair \(wall: host \+ device\)\s+([\d.]+)\s+[\d.]+\s+[\d.]+\s+(\d+)$", log, re.M)
    timed = wall is not None and wall.group(2) == "3"
    check(timed, "--profile times 3 pairs" + ("" if timed else ":\n" + log[-2000:]))
    check("(median device time per frame pair)" in log, "--profile's dispatch table is per frame pair")
    rows = [float(m.group(1)) for m in re.finditer(r"^\S+\s+([\d.]+)\s+[\d.]+%$", log, re.M)]
    check(len(rows) == 25, "--profile lists the 25 costliest dispatches (%d rows)" % len(rows))
    if wall:
        check(0 < sum(rows) <= float(wall.group(1)),
              "the 25 dispatches' medians sum to %.1f ms, within one pair's median wall time %s ms"
              % (sum(rows), wall.group(1)))
    shaders = log[log.find("\nshader "):]
    kernels = [(m.group(1), float(m.group(2)), int(m.group(3)))
               for m in re.finditer(r"^(\S+)\s+([\d.]+)\s+[\d.]+%\s+(\d+)$", shaders, re.M)]
    names = {k[0] for k in kernels}
    check(all(any(n.startswith(kernel) for n in names) for kernel in ("conv2d", "correlation", "warp")),
          "--profile's per-shader table names the matcher's kernels: %s" % sorted(names))
    dispatches = sum(k[2] for k in kernels)
    check(dispatches > len(rows), "the per-shader table counts every dispatch of a pair (%d)" % dispatches)
    # A shader's time in a pair holds its dispatches' times and lies within the pair's, so its
    # median lies between its costliest dispatch's median and the pair's median wall time.
    if wall and kernels and rows:
        check(all(0 < k[1] <= float(wall.group(1)) for k in kernels),
              "each shader's median lies within one pair's median wall time %s ms" % wall.group(1))
        check(max(k[1] for k in kernels) >= max(rows),
              "the costliest shader (%.1f ms) holds at least the costliest dispatch (%.1f ms)"
              % (max(k[1] for k in kernels), max(rows)))


if __name__ == "__main__":
    main()
    print("%d passed, %d failed" % (len(passes), len(failures)))
    sys.exit(1 if failures else 0)
