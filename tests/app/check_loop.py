"""End-to-end check of DytanVO's refinement loop, `dytanvo run --iterations N --seg-weights FILE
--midas-weights FILE --save-mask` (spec/pipeline.md §8; tests/reference/dytanvo_ref.py), against
the PyTorch reference on the n448 fixture pair (480x640 raw frames, segmentation at 576x768)
with the fixtures' random weights, for N = 2 and 3 with --init-mask none:

  * OUT/motions.txt: one line of 6 numbers, the last pose pass's motion, within 1e-3 of
    max|motion| of the reference;
  * OUT/mask/000000_iter{K}_prob.npy, K = 1 .. N-1: float32 480x640, the sigmoid probabilities of
    segmentation pass K before thresholding: mean |error| <= 1e-4, >= 99.9 % within 1e-3;
  * OUT/mask/000000.png: uint8 single channel 480x640, 255 where the last pass's P > thr, else 0;
    it must agree with the reference's binary mask except at pixels within 1e-4 of the threshold
    (and with the command's own iter{N-1} probabilities everywhere);
  * OUT/mask/000000_overlay.png: 3-channel uint8 480x640, identical to frame 000000 wherever the
    mask is 0 and changed where it is 1;
  * OUT/vcn/000000.npz and OUT/depth/000000.npy (--save-vcn, --save-depth inside the loop): the
    flow within the VCN check's bounds, the depth within 1e-4 of its largest value.

Two references: the full PyTorch pipeline, and the same pipeline fed the command's own
forward_VCN and MiDaS outputs (its --save-vcn / --save-depth files). The VCN's soft-argmax windows
follow near-ties of the cost volume (segnet.md quirk 5), so its flow differs from the reference's by
up to a few hundredths of a pixel at a few per cent of the points even when every stage matches to
float precision, and the cost maps (Sampson error x 2000, parallax directions) amplify that into
probability differences of up to ~1e-2 at ~0.1-0.3 % of the pixels. Against the fed reference
every bound above is asserted; against the full one the motion and mean bounds are, and the
fraction within 1e-3 is printed (the VCN outputs themselves are held to their bounds here and in
check_vcn.py).

Threshold decisions: a pixel whose probability sits within float noise of the threshold may go
either way. Per pass the raw pixels within 1e-5 of the threshold in the reference and the
decisions that differ are counted and printed; every differing decision must lie within 1e-4 of
the threshold. A differing decision changes the mask of the next pose pass, hence its motion and
the next pass's geometry, so the probability bounds of the passes after it are printed, not
asserted. The final motion bound is asserted regardless.

--stop-eps 1e9 at --iterations 3 stops after pass 2 (passes.txt, pass 2's motion).
Misuse: --iterations 2 with --seg-weights but without --midas-weights fails naming
--midas-weights; --iterations 0 and --stop-eps at one pass exit 2.

The reference (about a minute on one core: forward_VCN 576x768 ~23 s, MiDaS 448x576 ~43 s) runs
once for both N, while the first command runs, and is cached in WORK_DIR/reference_cache.npz,
keyed by the sizes and modification times of the fixture files and the reference sources.
DYTANVO_CHECK_THREADS sets torch's thread count (default 2).

Usage: check_loop.py DYTANVO_BINARY NETWORK_FIXTURE_DIR VCN_FIXTURE_DIR MIDAS_FIXTURE_DIR WORK_DIR
       check_loop.py --reference-only NETWORK_FIXTURE_DIR VCN_FIXTURE_DIR MIDAS_FIXTURE_DIR WORK_DIR"""
import glob
import json
import os
import shutil
import subprocess
import sys
import time

import cv2
import numpy as np
import torch

REF_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reference")
sys.path.insert(0, REF_DIR)
import dytanvo_ref as dr  # noqa: E402

ITERATIONS = (2, 3)
RAW_HW = (480, 640)
PROB_MEAN_TOL, PROB_TOL, PROB_WITHIN = 1e-4, 1e-3, 0.999
MOTION_TOL = 1e-3
NEAR_TOL = 1e-5            # "within float noise of the threshold" (counted, printed)
PNG_DIFF_TOL = 1e-4        # a binary-mask difference must sit this close to the threshold
FLOW_FILE, POSE_FILE, SEG_FILE, MIDAS_FILE = "flownet.pkl", "posenet.pkl", "segnet-sf.pth", "midas.pt"

failures = []


def check(condition, message):
    print(("ok   " if condition else "FAIL ") + message)
    if not condition:
        failures.append(message)


# ---------------------------------------------------------------------------------------
# reference
# ---------------------------------------------------------------------------------------
def _cache_key(paths):
    entries = []
    for p in sorted(paths):
        s = os.stat(p)
        entries.append([os.path.abspath(p), s.st_size, s.st_mtime_ns])
    return json.dumps({"files": entries, "iterations": list(ITERATIONS)})


def reference(fixture, vcn_dir, midas_dir, work):
    """{N: {"motion" (6,) float32, "probs" (N-1,480,640) float32, "thresholds" (N-1,) float32,
    "binary_raw" (480,640) bool}} from dytanvo_ref, from the cache when it is current."""
    inputs = [os.path.join(fixture, FLOW_FILE), os.path.join(fixture, POSE_FILE),
              os.path.join(fixture, "fixture.json"), os.path.join(vcn_dir, SEG_FILE),
              os.path.join(midas_dir, MIDAS_FILE)] + sorted(glob.glob(os.path.join(fixture, "frames", "*.png"))) \
        + sorted(glob.glob(os.path.join(REF_DIR, "*.py"))) + [os.path.abspath(__file__)]
    key = _cache_key(inputs)
    cache = os.path.join(work, "reference_cache.npz")
    if os.path.exists(cache):
        with np.load(cache) as z:
            if str(z["key"]) == key:
                print("reference: cached in %s" % cache)
                ref = {n: {"motion": z["motion%d" % n], "motions": z["motions%d" % n], "probs": z["probs%d" % n],
                           "thresholds": z["thresholds%d" % n], "binary_raw": z["binary%d" % n]}
                       for n in ITERATIONS}
                ref["vcn"] = {"flow": z["vcn_flow"], "depth": z["depth"]}
                return ref
    t0 = time.time()
    meta = json.load(open(os.path.join(fixture, "fixture.json")))
    k = meta["intrinsics_raw"]
    intr = (k["fx"], k["fy"], k["cx"], k["cy"])
    nets = dr.load_networks(os.path.join(fixture, FLOW_FILE), os.path.join(fixture, POSE_FILE),
                            os.path.join(vcn_dir, SEG_FILE), os.path.join(midas_dir, MIDAS_FILE))
    frames = [cv2.imread(os.path.join(fixture, "frames", "%06d.png" % i)) for i in (0, 1)]
    state = dr.prepare_pair(frames[0], frames[1], nets, *intr)   # matcher, forward_VCN, MiDaS: once
    ref = {}
    for n in ITERATIONS:
        r = dr.run_pair(frames[0], frames[1], nets, *intr, iterations=n, init_mask=None, state=state)
        ref[n] = {"motion": np.asarray(r["motion"], np.float32), "motions": np.stack(r["motions"]).astype(np.float32),
                  "probs": np.stack(r["probs"]).astype(np.float32),
                  "thresholds": np.asarray(r["thresholds"], np.float32), "binary_raw": r["binary_raw"] > 0}
    ref["vcn"] = {"flow": state["flowdc"][0][0].numpy(), "depth": state["midas"].numpy().reshape(448, -1)}
    sec = state["seconds"]
    print("reference: %.1f s with %d torch threads (matcher %.1f, forward_VCN %.1f, MiDaS %.1f)"
          % (time.time() - t0, torch.get_num_threads(), sec["flow"], sec["vcn"], sec["midas"]))
    arrays = {"key": np.array(key)}
    arrays.update({"vcn_flow": ref["vcn"]["flow"], "depth": ref["vcn"]["depth"]})
    for n in ITERATIONS:
        v = ref[n]
        arrays.update({"motion%d" % n: v["motion"], "motions%d" % n: v["motions"], "probs%d" % n: v["probs"],
                       "thresholds%d" % n: v["thresholds"], "binary%d" % n: v["binary_raw"]})
    tmp = cache + ".tmp.npz"
    np.savez(tmp, **arrays)
    os.replace(tmp, cache)
    return ref


# ---------------------------------------------------------------------------------------
# comparison
# ---------------------------------------------------------------------------------------
def compare_vcn(out, want):
    """--save-vcn and --save-depth inside the loop against the reference's forward_VCN and MiDaS."""
    vcn_path, depth_path = os.path.join(out, "vcn", "000000.npz"), os.path.join(out, "depth", "000000.npy")
    check(os.path.exists(vcn_path) and os.path.exists(depth_path), "vcn/000000.npz and depth/000000.npy written")
    if not (os.path.exists(vcn_path) and os.path.exists(depth_path)):
        return
    with np.load(vcn_path) as z:
        flow = z["flow"]
    err = np.abs(flow.astype(np.float64) - want["flow"])
    check(err.mean() <= 2e-3 and (err <= 0.1).mean() >= 0.999, "VCN flow (the loop's --save-vcn): mean |error| %.3g "
          "px (bound 2e-3), %.4f %% within 0.1 px" % (err.mean(), 100 * (err <= 0.1).mean()))
    depth = np.load(depth_path)
    rel = np.abs(depth - want["depth"]).max() / np.abs(want["depth"]).max()
    check(rel <= 1e-4, "MiDaS depth (the loop's --save-depth): max |error| %.3g of its max (bound 1e-4)" % rel)


def fed_reference(fixture, vcn_dir, midas_dir, out, n):
    """The reference loop for `n` passes fed the command's own forward_VCN and MiDaS outputs (its
    vcn/000000.npz and depth/000000.npy in `out`), in reference()'s form; None if they are missing."""
    vcn_path, depth_path = os.path.join(out, "vcn", "000000.npz"), os.path.join(out, "depth", "000000.npy")
    if not (os.path.exists(vcn_path) and os.path.exists(depth_path)):
        return None
    k = json.load(open(os.path.join(fixture, "fixture.json")))["intrinsics_raw"]
    intr = (k["fx"], k["fy"], k["cx"], k["cy"])
    nets = dr.load_networks(os.path.join(fixture, FLOW_FILE), os.path.join(fixture, POSE_FILE),
                            os.path.join(vcn_dir, SEG_FILE), None)
    frames = [cv2.imread(os.path.join(fixture, "frames", "%06d.png" % i)) for i in (0, 1)]
    state = dr.prepare_pair(frames[0], frames[1], nets, *intr, need_seg=False)
    state["imgLR"], state["noaug"] = dr.sr.prepare_input(frames[0], frames[1], nets["mean_L"], nets["mean_R"])
    state["seg_hw"] = tuple(state["imgLR"].shape[2:])
    with np.load(vcn_path) as z:
        state["flowdc"] = (torch.from_numpy(z["flow"][None]), torch.from_numpy(z["oor"][None]),
                           torch.from_numpy(z["dchange"][None, None]), torch.from_numpy(z["dc_unc"][None]))
    state["midas"] = torch.from_numpy(np.load(depth_path)[None])
    r = dr.run_pair(frames[0], frames[1], nets, *intr, iterations=n, init_mask=None, state=state)
    return {"motion": np.asarray(r["motion"], np.float32), "probs": np.stack(r["probs"]).astype(np.float32),
            "thresholds": np.asarray(r["thresholds"], np.float32), "binary_raw": r["binary_raw"] > 0}


def compare(out, want, n, frame0, fed):
    """Checks the outputs of one `--iterations n` run in `out` against the reference `want`: all
    bounds when it was `fed` the command's VCN and MiDaS outputs; else the motion and mean bounds,
    printing the rest."""
    tag = "N=%d %s" % (n, "(reference fed our VCN + MiDaS)" if fed else "(full reference)")
    assert_or_print = check if fed else lambda ok, message: print("info " + message)
    motions_path = os.path.join(out, "motions.txt")
    check(os.path.exists(motions_path), "%s: motions.txt written" % tag)
    motion = np.loadtxt(motions_path, ndmin=2) if os.path.exists(motions_path) else np.zeros((0, 6))
    check(motion.shape == (1, 6), "%s: motions.txt has one line of 6 numbers %s" % (tag, motion.shape))
    mask_dir = os.path.join(out, "mask")
    got_last = None
    flips_last = 0
    near_total = flips_total = 0
    earlier_flips = 0  # decisions of the earlier passes that differ: the later passes got other masks
    for k in range(1, n):
        thr = want["thresholds"][k - 1]
        ref_p = want["probs"][k - 1]
        path = os.path.join(mask_dir, "000000_iter%d_prob.npy" % k)
        check(os.path.exists(path), "%s pass %d: %s written" % (tag, k, os.path.relpath(path, out)))
        if not os.path.exists(path):
            continue          # a failure already; the later bounds stay asserted
        got = np.load(path)
        check(got.dtype == np.float32 and got.shape == RAW_HW, "%s pass %d: probabilities are float32 %s, got %s %s"
              % (tag, k, RAW_HW, got.dtype, got.shape))
        if got.shape != RAW_HW:
            continue
        check(bool(np.isfinite(got).all() and (got >= 0).all() and (got <= 1).all()),
              "%s pass %d: probabilities finite, in [0, 1]" % (tag, k))
        err = np.abs(got.astype(np.float64) - ref_p)
        near = int(dr.ambiguous_pixels(ref_p, thr, NEAR_TOL).sum())
        flips = int(((got > thr) != (ref_p > thr)).sum())
        print("info %s pass %d (thr %.4g): %d raw pixels within %g of the threshold in the reference, %d decisions "
              "differ from the reference's" % (tag, k, thr, near, NEAR_TOL, flips))
        # After a differing decision the pass's pose, hence its geometry, differs: not asserted.
        bound = (check if not earlier_flips else
                 lambda ok, message: print("info %s (not asserted: %d earlier decisions differ)" % (message, earlier_flips)))
        bound(err.mean() <= PROB_MEAN_TOL, "%s pass %d probabilities: mean |error| %.3g (bound %g), max %.3g"
              % (tag, k, err.mean(), PROB_MEAN_TOL, err.max()))
        within = float((err <= PROB_TOL).mean())
        (assert_or_print if not earlier_flips else bound)(
            within >= PROB_WITHIN, "%s pass %d probabilities: %.4f %% within %g (bound %g %%)"
            % (tag, k, 100 * within, PROB_TOL, 100 * PROB_WITHIN))
        flipped = (got > thr) != (ref_p > thr)
        far = flipped & (np.abs(ref_p.astype(np.float64) - float(thr)) > PNG_DIFF_TOL)
        (assert_or_print if not earlier_flips else bound)(
            not far.any(), "%s pass %d: every differing decision lies within %g of the threshold (%d do not)"
            % (tag, k, PNG_DIFF_TOL, int(far.sum())))
        earlier_flips += flips
        near_total += int((dr.ambiguous_pixels(ref_p, thr, NEAR_TOL) | ((got > thr) != (ref_p > thr))).sum())
        flips_total += flips
        if k == n - 1:
            got_last = got
            flips_last = flips

    png_path = os.path.join(mask_dir, "000000.png")
    png = cv2.imread(png_path, cv2.IMREAD_UNCHANGED) if os.path.exists(png_path) else None
    check(png is not None and png.dtype == np.uint8 and png.shape == RAW_HW,
          "%s: mask/000000.png is a uint8 single-channel %dx%d image, got %s"
          % (tag, RAW_HW[1], RAW_HW[0], None if png is None else (png.dtype, png.shape)))
    binary = None
    if png is not None and png.shape == RAW_HW:
        check(bool(np.isin(png, (0, 255)).all()), "%s: the mask PNG holds only 0 and 255 (%s)"
              % (tag, np.unique(png)[:8]))
        binary = png == 255
        ref_bin = want["binary_raw"]
        diff = binary != ref_bin
        thr = want["thresholds"][-1]
        dist = np.abs(want["probs"][-1].astype(np.float64) - float(thr))
        unexplained = diff & (dist > PNG_DIFF_TOL)
        print("info %s: the mask PNG differs from the reference's binary mask at %d pixels (%.2f %% set, reference "
              "%.2f %%)" % (tag, int(diff.sum()), 100 * binary.mean(), 100 * ref_bin.mean()))
        last_flips = earlier_flips - flips_last
        message = "%s: every mask PNG difference lies within %g of the threshold in the reference probabilities (%d " \
                  "do not)" % (tag, PNG_DIFF_TOL, int(unexplained.sum()))
        if last_flips:
            print("info %s (not asserted: %d earlier decisions differ)" % (message, last_flips))
        else:
            assert_or_print(not unexplained.any(), message)
        if got_last is not None:
            own = got_last > thr
            check(np.array_equal(binary, own), "%s: the mask PNG is the command's own iter%d probabilities > %.4g (%d "
                  "pixels differ)" % (tag, n - 1, thr, int((binary != own).sum())))

    overlay_path = os.path.join(mask_dir, "000000_overlay.png")
    overlay = cv2.imread(overlay_path, cv2.IMREAD_UNCHANGED) if os.path.exists(overlay_path) else None
    check(overlay is not None and overlay.dtype == np.uint8 and overlay.shape == RAW_HW + (3,),
          "%s: mask/000000_overlay.png is a 3-channel uint8 %dx%d image, got %s"
          % (tag, RAW_HW[1], RAW_HW[0], None if overlay is None else (overlay.dtype, overlay.shape)))
    if overlay is not None and overlay.shape == RAW_HW + (3,) and binary is not None:
        changed = (overlay != frame0).any(axis=2)
        check(not changed[~binary].any(), "%s: the overlay equals frame 000000 wherever the mask is 0 (%d pixels "
              "changed there)" % (tag, int(changed[~binary].sum())))
        frac = float(changed[binary].mean()) if binary.any() else 1.0
        check(frac >= 0.99, "%s: the overlay changes the frame where the mask is 1 (%.2f %% of those pixels)"
              % (tag, 100 * frac))

    print("info %s: %d raw pixels over the %d segmentation passes are within %g of the threshold in the reference "
          "or decided differently (%d decided differently)" % (tag, near_total, n - 1, NEAR_TOL, flips_total))
    if motion.shape == (1, 6):
        ref_m = want["motion"].astype(np.float64)
        rel = np.abs(motion[0] - ref_m).max() / np.abs(ref_m).max()
        text = "%s: final motion max |error| %.3g of max|motion| (bound %g): %s vs reference %s" % (
            tag, rel, MOTION_TOL, np.array2string(motion[0], precision=6), np.array2string(ref_m, precision=6))
        check(bool(np.isfinite(motion).all()), "%s: the motion is finite" % tag)
        check(rel <= MOTION_TOL, text + " (%d threshold decisions differ from the reference's)" % flips_total)


def check_stop_eps(binary, args, work, want3):
    """--stop-eps: a huge E stops after pass 2 of 3 (the change between passes 1 and 2 is below it):
    passes.txt says 2 and motions.txt holds pass 2's motion; without --iterations > 1 it is refused."""
    out = os.path.join(work, "stop_eps")
    shutil.rmtree(out, ignore_errors=True)
    p = run(binary, args + ["--iterations", "3", "--stop-eps", "1e9", "--out", out])
    log = p.communicate()[0]
    check(p.returncode == 0, "--iterations 3 --stop-eps 1e9 exits 0" + ("" if p.returncode == 0 else "\n" + log[-1500:]))
    if p.returncode == 0:
        passes = open(os.path.join(out, "passes.txt")).read().split()
        check(passes == ["2"], "--stop-eps 1e9: passes.txt says the pair used 2 of 3 passes: %s" % passes)
        motion = np.loadtxt(os.path.join(out, "motions.txt"), ndmin=2)[0]
        ref_m = want3["motions"][1].astype(np.float64)
        rel = np.abs(motion - ref_m).max() / np.abs(ref_m).max()
        check(rel <= MOTION_TOL, "--stop-eps 1e9: motions.txt holds pass 2's motion (max |error| %.3g of max|motion| "
              "against the reference's pass 2 of 3)" % rel)
    p = run(binary, args + ["--iterations", "1", "--stop-eps", "0.01", "--out", os.path.join(work, "stop_eps1")])
    log = p.communicate()[0]
    check(p.returncode == 2 and "--stop-eps" in log, "--stop-eps at one pass is a usage error (exit %d): %s"
          % (p.returncode, log.strip()[:200]))


def run(binary, args):
    """The command with the Khronos validation layer on (a validation message fails the check)."""
    return subprocess.Popen([binary, "run", "--quiet"] + args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, env=dict(os.environ, DYTANVO_VALIDATION="1"))


def main():
    reference_only = len(sys.argv) > 1 and sys.argv[1] == "--reference-only"
    if reference_only:
        fixture, vcn_dir, midas_dir, work = sys.argv[2:6]
        binary = None
    else:
        binary, fixture, vcn_dir, midas_dir, work = sys.argv[1:6]
    torch.set_num_threads(int(os.environ.get("DYTANVO_CHECK_THREADS", "2")))
    os.makedirs(work, exist_ok=True)
    t_start = time.time()
    meta = json.load(open(os.path.join(fixture, "fixture.json")))
    k = meta["intrinsics_raw"]
    intr = "%g,%g,%g,%g" % (k["fx"], k["fy"], k["cx"], k["cy"])
    frames = os.path.join(fixture, "frames")
    frame0 = cv2.imread(os.path.join(frames, "000000.png"))
    seg = ["--seg-weights", os.path.join(vcn_dir, SEG_FILE)]
    midas = ["--midas-weights", os.path.join(midas_dir, MIDAS_FILE)]
    common = ["--images", frames, "--intrinsics", intr, "--flow-weights", os.path.join(fixture, FLOW_FILE),
              "--pose-weights", os.path.join(fixture, POSE_FILE), "--init-mask", "none"]
    if reference_only:
        ref = reference(fixture, vcn_dir, midas_dir, work)
        for n, v in ref.items():
            print("N=%d motion %s; thresholds %s; %.2f %% masked" % (n, v["motion"], v["thresholds"],
                                                                      100 * v["binary_raw"].mean()))
        print("%.1f s" % (time.time() - t_start))
        return 0

    outs = {n: os.path.join(work, "loop_n%d" % n) for n in ITERATIONS}
    for o in outs.values():
        shutil.rmtree(o, ignore_errors=True)
    first = ITERATIONS[0]
    saves = ["--save-mask", "--save-vcn", "--save-depth"]
    proc = run(binary, common + seg + midas + ["--iterations", str(first), "--out", outs[first]] + saves)
    ref = reference(fixture, vcn_dir, midas_dir, work)   # while the first command runs
    for n in ITERATIONS:
        if n != first:
            proc = run(binary, common + seg + midas + ["--iterations", str(n), "--out", outs[n]] + saves)
        log = proc.communicate()[0]
        check("[vulkan validation]" not in log, "--iterations %d: no validation message" % n)
        check(proc.returncode == 0, "dytanvo run --iterations %d --seg-weights --midas-weights %s exits 0%s"
              % (n, " ".join(saves), "" if proc.returncode == 0 else " (exit %d)\n%s" % (proc.returncode,
                                                                                       log.strip()[-2000:])))
        if proc.returncode == 0:
            if n == first:
                compare_vcn(outs[n], ref["vcn"])
            fed = fed_reference(fixture, vcn_dir, midas_dir, outs[n], n)
            if fed is not None:
                compare(outs[n], fed, n, frame0, fed=True)
            compare(outs[n], ref[n], n, frame0, fed=False)

    check_stop_eps(binary, common + seg + midas, work, ref[3])
    p = run(binary, common + seg + ["--iterations", "2", "--out", os.path.join(work, "no_midas")])
    log = p.communicate()[0]
    check(p.returncode != 0 and "--midas-weights" in log,
          "--iterations 2 without --midas-weights fails naming it (exit %d): %s" % (p.returncode, log.strip()[:300]))
    p = run(binary, common + seg + midas + ["--iterations", "0", "--out", os.path.join(work, "zero_iterations")])
    log = p.communicate()[0]
    check(p.returncode == 2, "--iterations 0 is a usage error (exit %d, want 2): %s" % (p.returncode, log.strip()[:300]))
    print("%.1f s" % (time.time() - t_start))
    print("%d failed" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
