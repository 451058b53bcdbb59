"""End-to-end check of `dytanvo run --midas-weights FILE --save-depth` against the PyTorch
reference: frame t of the pair, prepared as the segmentation network prepares it (cv2.resize to
the SegNet size, /255, ImageNet mean/std in B,G,R order, bilinear to 448 x Wm; spec/segnet.md
§1.2, §1.4, §6.5), through MidasNet (tests/reference/midas_ref.py) with the fixture's random
weights, must match depth/000000.npy; the PNG must be there; misuse must fail clearly.

Usage: check_depth.py DYTANVO_BINARY NETWORK_FIXTURE_DIR MIDAS_FIXTURE_DIR WORK_DIR"""
import json
import math
import os
import shutil
import subprocess
import sys

import cv2
import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reference"))
from midas_ref import MidasNet  # noqa: E402

failures = []


def check(condition, message):
    print(("ok   " if condition else "FAIL ") + message)
    if not condition:
        failures.append(message)


def run(command):
    """The command with the Khronos validation layer on: a validation message fails the check."""
    p = subprocess.run(command, capture_output=True, text=True, env=dict(os.environ, DYTANVO_VALIDATION="1"))
    if "[vulkan validation]" in p.stderr:
        check(False, "%s: no validation message: %s" % (command[-1], p.stderr[p.stderr.index("[vulkan validation]"):][:400]))
    return p


def ceil64(v):
    down = math.floor(v / 64) * 64
    return down + 64 if down < v else down


def reference_depth(frame_path, midas_path):
    bgr = cv2.imread(frame_path)
    h_seg, w_seg = ceil64(1.2 * bgr.shape[0]), ceil64(1.2 * bgr.shape[1])
    wm = int((w_seg * 448 / h_seg) // 32 * 32)
    resized = cv2.resize(bgr, (w_seg, h_seg))
    img = np.float32(resized / 255.0)  # B, G, R as the reference keeps it
    u = torch.from_numpy(img).permute(2, 0, 1)[None].contiguous()
    mean = torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1)
    std = torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1)
    u = F.interpolate((u - mean) / std, size=(448, wm), mode="bilinear", align_corners=False)
    net = MidasNet().eval()
    net.load_state_dict(torch.load(midas_path, map_location="cpu"))
    with torch.no_grad():
        return net(u)[0].numpy(), (448, wm)


def main():
    binary, fixture, midas_dir, work = sys.argv[1:5]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    meta = json.load(open(os.path.join(fixture, "fixture.json")))
    k = meta["intrinsics_raw"]
    intr = "%g,%g,%g,%g" % (k["fx"], k["fy"], k["cx"], k["cy"])
    frames = os.path.join(fixture, "frames")
    midas = os.path.join(midas_dir, "midas.pt")
    common = ["--images", frames, "--intrinsics", intr, "--flow-weights", os.path.join(fixture, "flownet.pkl"),
              "--pose-weights", os.path.join(fixture, "posenet.pkl"), "--init-mask", "none"]
    out = os.path.join(work, "depth_run")
    p = run([binary, "run", "--quiet"] + common + ["--out", out, "--midas-weights", midas, "--save-depth"])
    check(p.returncode == 0, "dytanvo run --save-depth exits 0\n" + p.stderr)
    if p.returncode == 0:
        got = np.load(os.path.join(out, "depth", "000000.npy"))
        want, shape = reference_depth(os.path.join(frames, "000000.png"), midas)
        check(got.dtype == np.float32 and got.shape == shape, "depth/000000.npy is float32 %s, got %s %s"
              % (shape, got.dtype, got.shape))
        if got.shape == want.shape:
            scale = float(np.abs(want).max())
            err = float(np.abs(got - want).max())
            check(np.isfinite(got).all() and (got >= 0).all(), "depth is finite and non-negative")
            check(err <= 1e-4 * scale, "depth matches the PyTorch reference: max |error| %.3g of max %.3g (%.2g relative)"
                  % (err, scale, err / max(scale, 1e-30)))
        png = cv2.imread(os.path.join(out, "depth", "000000.png"))
        check(png is not None and png.shape == (shape[0], shape[1], 3), "depth/000000.png is a %dx%d colour image"
              % shape)
        check(os.path.getsize(os.path.join(out, "motions.txt")) > 0, "motions.txt written beside the depth")
    p = run([binary, "run", "--quiet"] + common + ["--out", os.path.join(work, "no_midas"), "--save-depth"])
    check(p.returncode == 2 and "--save-depth needs --midas-weights" in p.stderr,
          "--save-depth without --midas-weights is a usage error (exit %d): %s" % (p.returncode, p.stderr.strip()))
    p = run([binary, "run", "--quiet"] + common + ["--out", os.path.join(work, "wrong_file"), "--save-depth",
                                                  "--midas-weights", os.path.join(fixture, "posenet.pkl")])
    check(p.returncode != 0 and "MiDaS" in p.stderr, "a pose-network file as --midas-weights is refused naming MiDaS: "
          + p.stderr.strip()[:200])
    print("%d failed" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
