"""PyTorch CPU peer for dytanvo-bench --loop: DytanVO's whole frame pair as the pipeline written
from the spec runs it (tests/reference/dytanvo_ref.py: matcher, forward_VCN and MiDaS once, then
the refinement loop), with random weights of all four networks, on synthetic raw frames of the
same size, at the same thread count. Reads {threads, raw_height, raw_width, height, width,
iterations, pairs, warmup} as JSON on stdin; prints {"<N>": {"pair_ms", "matching_ms", "vcn_ms",
"midas_ms", "loop_ms"}} (medians over the timed pairs)."""
import json
import os
import statistics
import sys
import time

import cv2
import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "reference"))
import dytanvo_ref as dr  # noqa: E402
import midas_ref as mr  # noqa: E402
import segnet_ref as sr  # noqa: E402
from make_network_fixtures import init_weights  # noqa: E402
from pose_ref import VONet  # noqa: E402


def networks():
    vonet = VONet()
    init_weights(vonet, 1)
    _, midas_sd = mr.random_midas_state(4)
    midas = mr.MidasNet().eval()
    midas.load_state_dict(midas_sd)
    return {"flow": vonet.flowNet.eval(), "pose": vonet.flowPoseNet.eval(),
            "seg": sr.random_weights(sr.SegNetVCN(exp_unc=True), 3).eval(),
            "mean_L": np.full(3, 0.4), "mean_R": np.full(3, 0.4), "midas": midas}


def frames(h, w, count):
    rng = np.random.default_rng(5)
    coarse = rng.integers(0, 256, (h // 8 + 8, w // 8 + 8, 3), dtype=np.uint8)
    texture = cv2.resize(coarse, (w + 64, h + 64), interpolation=cv2.INTER_CUBIC)
    return [texture[(k * 2) % 48:(k * 2) % 48 + h, (k * 3) % 48:(k * 3) % 48 + w].copy() for k in range(count)]


def main():
    req = json.load(sys.stdin)
    torch.set_num_threads(int(req["threads"]))
    h, w = int(req["raw_height"]), int(req["raw_width"])
    vo_hw = (int(req["height"]), int(req["width"]))
    nets = networks()
    fx = 320.0 * w / 640
    warmup, pairs = int(req["warmup"]), int(req["pairs"])
    seq = frames(h, w, warmup + pairs + 1)
    times = {str(n): {k: [] for k in ("pair_ms", "matching_ms", "vcn_ms", "midas_ms", "loop_ms")}
             for n in req["iterations"]}
    with torch.no_grad():
        for i in range(warmup + pairs):
            a, b = seq[i], seq[i + 1]
            for n in req["iterations"]:
                t0 = time.perf_counter()
                state = dr.prepare_pair(a, b, nets, fx, fx, w / 2, h / 2, vo_hw=vo_hw, need_seg=n > 1)
                t1 = time.perf_counter()
                dr.run_pair(a, b, nets, fx, fx, w / 2, h / 2, iterations=n, state=state, vo_hw=vo_hw)
                t2 = time.perf_counter()
                if i < warmup:
                    continue
                t = times[str(n)]
                sec = state["seconds"]
                t["pair_ms"].append((t2 - t0) * 1e3)
                t["matching_ms"].append(sec["flow"] * 1e3)
                t["vcn_ms"].append(sec.get("vcn", 0.0) * 1e3)
                t["midas_ms"].append(sec.get("midas", 0.0) * 1e3)
                t["loop_ms"].append((t2 - t1) * 1e3)
    print(json.dumps({n: {k: statistics.median(v) for k, v in t.items()} for n, t in times.items()}))


if __name__ == "__main__":
    main()
