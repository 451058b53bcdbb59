"""PyTorch CPU peer for dytanvo-bench's MiDaS stage: MidasNet from the spec
(tests/reference/midas_ref.py) with random weights at the same size and thread count. Reads
{threads, height, width, runs, warmup} as JSON on stdin, prints {"midas_ms": median ms}."""
import json
import os
import statistics
import sys
import time

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "reference"))
from midas_ref import MidasNet  # noqa: E402


def main():
    req = json.load(sys.stdin)
    torch.set_num_threads(int(req["threads"]))
    net = MidasNet().eval()
    x = torch.randn(1, 3, int(req["height"]), int(req["width"]))
    times = []
    with torch.no_grad():
        for i in range(int(req["warmup"]) + int(req["runs"])):
            t0 = time.perf_counter()
            net(x)
            if i >= int(req["warmup"]):
                times.append((time.perf_counter() - t0) * 1000.0)
    print(json.dumps({"midas_ms": statistics.median(times)}))


if __name__ == "__main__":
    main()
