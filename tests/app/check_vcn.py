"""End-to-end check of `dytanvo run --seg-weights FILE --save-vcn` against the PyTorch reference:
the frame pair prepared as SegNet prepares it (cv2.resize to the SegNet size, RGB, /255 minus
the checkpoint's mean_L / mean_R; spec/segnet.md §1.2-§1.4) through forward_VCN
(tests/reference/segnet_ref.py) with the fixture's random weights must match vcn/000000.npz to
the issue's targets; the variant follows the file name unless --seg-variant says otherwise;
misuse must fail clearly.

`weights_tool verify --strict` accepts the rigidmask-format file (alias spellings, input means and
iteration count are ignored as the reference ignores them).

Usage: check_vcn.py DYTANVO_BINARY WEIGHTS_TOOL NETWORK_FIXTURE_DIR VCN_FIXTURE_DIR WORK_DIR"""
import json
import os
import shutil
import subprocess
import sys

import cv2
import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reference"))
import segnet_ref as sr  # noqa: E402

failures = []


def check(condition, message):
    print(("ok   " if condition else "FAIL ") + message)
    if not condition:
        failures.append(message)


def reference(frames, checkpoint):
    model, mean_l, mean_r, missing = sr.load_checkpoint(checkpoint)
    a, b = (cv2.imread(os.path.join(frames, n)) for n in ("000000.png", "000001.png"))
    img, _ = sr.prepare_input(a, b, mean_l, mean_r)
    with torch.no_grad():
        flow, oor, dchange, dc_unc = model.forward_vcn(img)
    return {"flow": flow[0].numpy(), "oor": oor[0].numpy(), "dchange": dchange[0, 0].numpy(), "dc_unc": dc_unc[0].numpy()}


def compare(got, want):
    for name, tol_mean, tol, within in (("flow", 2e-3, 0.1, 0.999), ("oor", 1e-4, None, None),
                                        ("dchange", 2e-3, 1e-2, 0.99), ("dc_unc", 1e-4, None, None)):
        g, w = got[name], want[name]
        check(g.dtype == np.float32 and g.shape == w.shape, "%s is float32 %s, got %s %s" % (name, w.shape, g.dtype, g.shape))
        if g.shape != w.shape:
            continue
        err = np.abs(g.astype(np.float64) - w)
        check(np.isfinite(g).all(), "%s is finite" % name)
        check(err.mean() <= tol_mean, "%s mean |error| %.3g <= %g" % (name, err.mean(), tol_mean))
        if tol is not None:
            check((err <= tol).mean() >= within, "%s: %.4f %% within %g (>= %g %%)" % (name, 100 * (err <= tol).mean(), tol,
                                                                                    100 * within))


def run(binary, common, out, extra):
    """The command with the Khronos validation layer on: a validation message fails the check."""
    p = subprocess.run([binary, "run", "--quiet"] + common + ["--out", out] + extra, capture_output=True, text=True,
                       env=dict(os.environ, DYTANVO_VALIDATION="1"))
    if "[vulkan validation]" in p.stderr:
        check(False, "%s: no validation message: %s" % (out, p.stderr[p.stderr.index("[vulkan validation]"):][:400]))
    return p


def main():
    binary, weights_tool, fixture, vcn_dir, work = sys.argv[1:6]
    torch.set_num_threads(2)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    meta = json.load(open(os.path.join(fixture, "fixture.json")))
    k = meta["intrinsics_raw"]
    frames = os.path.join(fixture, "frames")
    checkpoint = os.path.join(vcn_dir, "segnet-sf.pth")
    common = ["--images", frames, "--intrinsics", "%g,%g,%g,%g" % (k["fx"], k["fy"], k["cx"], k["cy"]),
              "--flow-weights", os.path.join(fixture, "flownet.pkl"), "--pose-weights", os.path.join(fixture, "posenet.pkl"),
              "--init-mask", "none"]
    out = os.path.join(work, "vcn_run")
    p = run(binary, common, out, ["--seg-weights", checkpoint, "--save-vcn"])
    check(p.returncode == 0, "dytanvo run --save-vcn exits 0\n" + p.stderr)
    want = reference(frames, checkpoint)
    if p.returncode == 0:
        with np.load(os.path.join(out, "vcn", "000000.npz")) as z:
            check(sorted(z.files) == ["dc_unc", "dchange", "flow", "oor"], "the npz holds flow, oor, dchange, dc_unc: %s"
                  % sorted(z.files))
            compare({n: z[n] for n in z.files}, want)
        check(os.path.getsize(os.path.join(out, "motions.txt")) > 0, "motions.txt written beside the VCN outputs")

    # A file named like the KITTI variant is read as one (one depth-change output): the SceneFlow
    # file then has the wrong shapes, unless --seg-variant sf overrides the name.
    kitti_named = os.path.join(work, "segnet-kitti.pth")
    shutil.copy(checkpoint, kitti_named)
    p = run(binary, common, os.path.join(work, "kitti_name"), ["--seg-weights", kitti_named, "--save-vcn"])
    check(p.returncode != 0 and "dcnet" in p.stderr, "a SceneFlow file named *kitti* is refused naming dcnet: "
          + p.stderr.strip()[:300])
    p = run(binary, common, os.path.join(work, "kitti_override"),
            ["--seg-weights", kitti_named, "--seg-variant", "sf", "--save-vcn"])
    check(p.returncode == 0, "--seg-variant sf overrides the name\n" + p.stderr)
    if p.returncode == 0:
        with np.load(os.path.join(work, "kitti_override", "vcn", "000000.npz")) as z:
            check(np.array_equal(z["dc_unc"], np.load(os.path.join(out, "vcn", "000000.npz"))["dc_unc"]),
                  "the overridden run gives the same outputs")

    p = subprocess.run([weights_tool, "verify", "--model", "segnet", "--strict", checkpoint], capture_output=True, text=True)
    check(p.returncode == 0 and "0 unexpected" in p.stdout, "weights_tool verify --strict accepts the checkpoint: "
          + p.stdout.strip().splitlines()[-1] if p.stdout.strip() else p.stderr)
    p = run(binary, common, os.path.join(work, "no_seg"), ["--save-vcn"])
    check(p.returncode == 2 and "--save-vcn needs --seg-weights" in p.stderr,
          "--save-vcn without --seg-weights is a usage error (exit %d): %s" % (p.returncode, p.stderr.strip()))
    p = run(binary, common, os.path.join(work, "wrong_file"),
            ["--save-vcn", "--seg-weights", os.path.join(fixture, "posenet.pkl")])
    check(p.returncode != 0 and "segmentation" in p.stderr, "a pose-network file as --seg-weights is refused naming the "
          "segmentation network: " + p.stderr.strip()[:200])
    print("%d failed" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
