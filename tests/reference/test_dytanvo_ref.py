#!/usr/bin/python3
"""Self-test of dytanvo_ref.run_pair on the network fixtures (random weights):
  * iterations = 1 with an all-zero mask reproduces the n448 fixture's motion (the one
    check_run.py holds `dytanvo run --iterations 1 --init-mask none` to) bit for bit, and its
    masked flow x20;
  * iterations = 2 and 3: the probabilities are finite and in [0, 1], the quarter masks in
    [0, 1] (multiples of 0.25 for this pure-crop geometry), the binary masks are P > thr, the
    thresholds follow pipeline §8.1, and pass 1 does not depend on the iteration count
    (nor does segmentation pass 1's probability map; only its threshold does).

    /usr/bin/python3 tests/reference/test_dytanvo_ref.py [NETWORKS_DIR]
NETWORKS_DIR defaults to build/fixtures/networks (needs n448, vcn256, midas128)."""
import json
import os
import sys
import time

import cv2
import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import dytanvo_ref as dr  # noqa: E402
from safetensors_io import load_file  # noqa: E402

failures = []


def check(cond, msg):
    print(("ok   " if cond else "FAIL ") + msg)
    if not cond:
        failures.append(msg)


def main():
    torch.set_num_threads(1)
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "..", "..", "build", "fixtures",
                                                              "networks")
    n448, vcn, midas = (os.path.join(root, d) for d in ("n448", "vcn256", "midas128"))
    meta = json.load(open(os.path.join(n448, "fixture.json")))
    check(meta["mask"]["kind"] == "none", "the n448 fixture motion was computed with an all-zero mask")
    k = meta["intrinsics_raw"]
    intr = (k["fx"], k["fy"], k["cx"], k["cy"])
    t_start = time.time()
    nets = dr.load_networks(os.path.join(n448, "flownet.pkl"), os.path.join(n448, "posenet.pkl"),
                            os.path.join(vcn, "segnet-sf.pth"), os.path.join(midas, "midas.pt"))
    t_load = time.time() - t_start
    check(nets["midas_override"] == 0, "the fixture SegNet file carries no module.midas.* keys")
    frames = [cv2.imread(os.path.join(n448, "frames", "%06d.png" % i)) for i in (0, 1)]
    t0 = time.time()
    state = dr.prepare_pair(frames[0], frames[1], nets, *intr)
    t_prep = time.time() - t0
    check(state["seg_hw"] == (576, 768) and state["raw_hw"] == (480, 640),
          "segmentation size 576x768 for the 480x640 frames (%s)" % (state["seg_hw"],))

    t0 = time.time()
    r1 = dr.run_pair(frames[0], frames[1], nets, *intr, iterations=1, state=state)
    t1 = time.time() - t0
    want = np.asarray(meta["motion"], dtype=np.float32)
    check(len(r1["motions"]) == 1 and not r1["probs"] and r1["binary_raw"] is None,
          "iterations 1: one pose pass, no segmentation")
    check(np.array_equal(r1["motion"], want), "iterations 1 reproduces fixture.json motion exactly: %s vs %s"
          % (r1["motion"], want))
    ref_flow = load_file(os.path.join(n448, "intermediates_pose.safetensors"))["flow_out_x20"][0]
    check(np.array_equal(r1["flow_out"], ref_flow), "iterations 1 flow_out equals the fixture's flow_out_x20")

    runs = {}
    for n in (2, 3):
        t0 = time.time()
        r = dr.run_pair(frames[0], frames[1], nets, *intr, iterations=n, state=state)
        runs[n] = (r, time.time() - t0)
        check(len(r["motions"]) == n and len(r["probs"]) == n - 1 and len(r["masks"]) == n - 1,
              "iterations %d: %d motions, %d probability maps, %d masks" % (n, n, n - 1, n - 1))
        check(np.array_equal(r["motions"][0], r1["motion"]), "iterations %d: pass 1 equals the one-pass motion" % n)
        want_thr = [0.7] if n == 2 else [0.95, 0.7]
        check(np.allclose(r["thresholds"], want_thr), "iterations %d thresholds %s" % (n, r["thresholds"]))
        for i, (p, b, m, t) in enumerate(zip(r["probs"], r["binary_raws"], r["masks"], r["thresholds"]), 1):
            check(p.dtype == np.float32 and p.shape == (480, 640), "N=%d pass %d: probs float32 480x640" % (n, i))
            check(bool(np.isfinite(p).all() and (p >= 0).all() and (p <= 1).all()),
                  "N=%d pass %d: probs finite in [0,1] (min %.4f max %.4f mean %.4f)" % (n, i, p.min(), p.max(), p.mean()))
            check(np.array_equal(b, (p > t).astype(np.float64)), "N=%d pass %d: binary mask = P > %.3f (%.2f %% set, "
                  "%d pixels within 1e-5 of the threshold)" % (n, i, t, 100 * b.mean(),
                                                               int(dr.ambiguous_pixels(p, t).sum())))
            check(m.dtype == np.float32 and m.shape == (112, 160) and (m >= 0).all() and (m <= 1).all()
                  and np.array_equal(m * 4, np.round(m * 4)),
                  "N=%d pass %d: quarter mask 112x160 in [0,1], multiples of 0.25 (mean %.4f)" % (n, i, m.mean()))
            # quarter mask = 2x2 mean of rows 4i+1..4i+2, cols 4j+1..4j+2 of the centre crop
            crop = b[16:16 + 448]
            q = crop.reshape(112, 4, 160, 4)[:, 1:3, :, 1:3].mean((1, 3))
            check(np.array_equal(m, q.astype(np.float32)), "N=%d pass %d: quarter mask = crop + x1/4 of the binary "
                  "mask" % (n, i))
        check(bool(np.isfinite(r["motion"]).all()), "iterations %d: motion %s" % (n, r["motion"]))
        fo = r["flow_out"]
        check(fo.shape == (2, 112, 160) and np.array_equal(fo[:, r["masks"][-1] > 0], np.zeros_like(fo[:, r["masks"][-1] > 0])),
              "iterations %d: flow_out is zero wherever the last mask is > 0" % n)
    r2, r3 = runs[2][0], runs[3][0]
    check(np.array_equal(r2["logits"][0], r3["logits"][0]) and np.array_equal(r2["probs"][0], r3["probs"][0]),
          "segmentation pass 1 gives the same probabilities at N = 2 and 3")
    check(not np.array_equal(r2["motion"], r1["motion"]), "the refined motion differs from the one-pass motion")
    # cv2 agrees with the OpenCV emulation on the quarter downscale of the binary mask
    crop = np.ascontiguousarray(r2["binary_raw"][16:16 + 448])
    check(np.array_equal(cv2.resize(crop, (0, 0), fx=0.25, fy=0.25, interpolation=cv2.INTER_LINEAR).astype(np.float32),
                         r2["masks"][0]), "cv2.resize(x0.25) of the cropped mask = the reference quarter mask")
    print("motions N=2: %s\nmotions N=3: %s" % (np.array(r2["motions"]), np.array(r3["motions"])))
    print("seconds: load %.1f, prepare %.1f (flow %.1f, vcn %.1f, midas %.1f), loop N=1 %.1f, N=2 %.1f, N=3 %.1f, "
          "total %.1f (1 thread)" % (t_load, t_prep, state["seconds"]["flow"], state["seconds"]["vcn"],
                                     state["seconds"]["midas"], t1, runs[2][1], runs[3][1], time.time() - t_start))
    print("%d failed" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
