"""PyTorch CPU peer for dytanvo-bench's single-network stages: MidasNet (midas_ref.py) or
SegNet's forward_VCN (segnet_ref.py), models from the spec with random weights, at the same size
and thread count. Reads {network, threads, height, width, runs, warmup} as JSON on stdin, prints
{"ms": median ms}."""
import json
import os
import statistics
import sys
import time

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "reference"))


def model_and_input(network, h, w):
    if network == "midas":
        from midas_ref import MidasNet
        return MidasNet().eval(), torch.randn(1, 3, h, w)
    import segnet_ref
    net = segnet_ref.random_weights(segnet_ref.SegNetVCN(exp_unc=True), 3)
    return net.forward_vcn, torch.randn(2, 3, h, w)


def main():
    req = json.load(sys.stdin)
    torch.set_num_threads(int(req["threads"]))
    run, x = model_and_input(req.get("network", "midas"), int(req["height"]), int(req["width"]))
    times = []
    with torch.no_grad():
        for i in range(int(req["warmup"]) + int(req["runs"])):
            t0 = time.perf_counter()
            run(x)
            if i >= int(req["warmup"]):
                times.append((time.perf_counter() - t0) * 1000.0)
    print(json.dumps({"ms": statistics.median(times)}))


if __name__ == "__main__":
    main()
