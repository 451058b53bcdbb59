"""PyTorch CPU peer for conv2d_bench: reads {threads, iterations, shapes[]} as JSON on stdin,
times each convolution (median of `iterations` runs after one warm-up) and prints
{name: milliseconds} as JSON."""
import json
import statistics
import sys
import time

import torch
import torch.nn.functional as F


def main():
    req = json.load(sys.stdin)
    torch.set_num_threads(int(req["threads"]))
    out = {}
    with torch.no_grad():
        for s in req["shapes"]:
            x = torch.randn(s.get("batch", 1), s["cin"], s["h"], s["w"])
            w = torch.randn(s["cout"], s["cin"], 3, 3) * 0.05
            b = torch.randn(s["cout"]) * 0.1

            def run():
                y = F.conv2d(x, w, b, stride=s["stride"], padding=s["dilation"], dilation=s["dilation"])
                return F.leaky_relu(y, 0.1) if s["leaky"] else y

            run()
            times = []
            for _ in range(int(req["iterations"])):
                t0 = time.perf_counter()
                run()
                times.append((time.perf_counter() - t0) * 1e3)
            out[s["name"]] = statistics.median(times)
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
