"""PyTorch CPU peer for dytanvo-bench: the same PWC-DC matcher and VOFlowRes pose network
(tests/reference, written from the spec; correlation and warp in plain torch, as there is no
CPU kernel upstream) at the same size and thread count. Reads {threads, height, width, pairs,
warmup} as JSON on stdin, prints median milliseconds {matching_ms, pose_ms, pair_ms}."""
import json
import os
import statistics
import sys
import time

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "reference"))
from pose_ref import VOFlowRes  # noqa: E402
from pwc_ref import PWCDCNet  # noqa: E402


def main():
    req = json.load(sys.stdin)
    torch.set_num_threads(int(req["threads"]))
    H, W = int(req["height"]), int(req["width"])
    pwc, pose = PWCDCNet().eval(), VOFlowRes().eval()
    x = torch.rand(1, 6, H, W)
    pose_in = torch.rand(1, 5, H // 4, W // 4)
    match, poses = [], []
    with torch.no_grad():
        for i in range(int(req["warmup"]) + int(req["pairs"])):
            t0 = time.perf_counter()
            flow = pwc(x)
            t1 = time.perf_counter()
            pose_in[:, :2] = flow
            pose(pose_in)
            t2 = time.perf_counter()
            if i >= int(req["warmup"]):
                match.append((t1 - t0) * 1e3)
                poses.append((t2 - t1) * 1e3)
    json.dump({"matching_ms": statistics.median(match), "pose_ms": statistics.median(poses),
               "pair_ms": statistics.median([a + b for a, b in zip(match, poses)])}, sys.stdout)


if __name__ == "__main__":
    main()
