#!/usr/bin/python3
"""Generate a deterministic fixture (random weights + random normalised input) for the
C++ port of the MiDaS v2.1 depth network (midas.md; model in midas_ref.py).

    /usr/bin/python3 tests/reference/make_midas_fixtures.py --out DIR [--size 128x160]
        [--seed 0] [--threads 1] [--verbose]

Writes into DIR:
    midas.pt                        torch.save (default zip format) of the plain state dict,
                                    666 entries in upstream order, incl. the int64
                                    num_batches_tracked counters -- laid out like the
                                    released midas_v21_384.pt
    input.safetensors               "input" [1,3,H,W] float32 = torch.randn from
                                    torch.Generator(seed + 1000) (scale 1.0; stands for an
                                    already normalised and resized image)
    intermediates_midas.safetensors the named intermediates of midas_ref.py (float32, NCHW;
                                    "out" is [1,1,H,W], the network output before the
                                    channel squeeze)
    fixture.json                    size, seed, parameter count, output statistics
                                    (out_min/out_max/out_mean/positive_fraction) and
                                    per-intermediate shapes and statistics

Weights: midas_ref.random_midas_state(seed) (scaled kaiming normal, non-trivial BN
statistics, last bias calibrated so that ~75 % of the output pixels are > 0).
H and W must be multiples of 32.  Verify a directory with
    /usr/bin/python3 tests/reference/test_midas_ref.py -k none --fixture DIR
"""

import argparse
import json
import os
import sys
import time
from collections import OrderedDict

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import midas_ref as mr  # noqa: E402
import safetensors_io as st  # noqa: E402


def _stats(t):
    t = t.detach().double()
    return OrderedDict([("shape", list(t.shape)), ("min", float(t.min())), ("max", float(t.max())),
                        ("mean", float(t.mean())), ("std", float(t.std()) if t.numel() > 1 else 0.0),
                        ("absmean", float(t.abs().mean())),
                        ("zero_fraction", float((t == 0).double().mean()))])


def make_input(H, W, seed):
    g = torch.Generator().manual_seed(int(seed) + 1000)
    return torch.randn(1, 3, H, W, generator=g, dtype=torch.float32)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--size", default="128x160", help="network input HxW (default 128x160; "
                    "the SegNet size is 448x576)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--verbose", action="store_true", help="print per-tensor statistics")
    args = ap.parse_args(argv)

    t_start = time.time()
    torch.set_num_threads(args.threads)
    H, W = (int(v) for v in args.size.lower().split("x"))
    if H % 32 or W % 32 or H < 32 or W < 32:
        raise SystemExit("size %dx%d invalid: H and W must be positive multiples of 32" % (H, W))
    os.makedirs(args.out, exist_ok=True)

    net, sd = mr.random_midas_state(args.seed)
    x = make_input(H, W, args.seed)
    t_run = time.time()
    y, inter = mr.midas_forward_with_intermediates(net, x)
    t_run = time.time() - t_run

    # sanity: activations O(1), output non-trivial
    for name, t in inter.items():
        assert torch.isfinite(t).all(), name
        am, mx = float(t.abs().mean()), float(t.abs().max())
        assert am > 1e-2 and mx < 1e3, "%s out of range (mean|x| %g, max|x| %g)" % (name, am, mx)
    pos = float((y > 0).double().mean())
    assert pos > 0.05, "output almost all zero (%.3f > 0)" % pos
    if args.verbose:
        for name, t in inter.items():
            s = _stats(t)
            print("%-11s %-20s min %+9.4f max %+9.4f mean %+8.4f std %8.4f zero %.3f" % (
                name, tuple(t.shape), s["min"], s["max"], s["mean"], s["std"], s["zero_fraction"]))

    meta = {"generator": "tests/reference/make_midas_fixtures.py", "seed": str(args.seed),
            "size": "%dx%d" % (H, W)}
    state = OrderedDict((k, v.detach().clone()) for k, v in sd.items())
    torch.save(state, os.path.join(args.out, "midas.pt"))
    st.save_file(OrderedDict([("input", x)]), os.path.join(args.out, "input.safetensors"), meta)
    st.save_file(inter, os.path.join(args.out, "intermediates_midas.safetensors"), meta)

    fixture = OrderedDict()
    fixture["size"] = [H, W]
    fixture["seed"] = args.seed
    fixture["params"] = mr.param_breakdown(state)["total"]
    fixture["out_min"] = float(y.min())
    fixture["out_max"] = float(y.max())
    fixture["out_mean"] = float(y.double().mean())
    fixture["positive_fraction"] = pos
    fixture["state_dict_entries"] = len(state)
    fixture["output_shape"] = list(y.shape)
    fixture["input"] = "input.safetensors: input [1,3,H,W] = randn(Generator(seed + 1000))"
    fixture["weights"] = ("midas.pt: torch.save zip, plain state dict (midas_v21_384.pt layout); "
                          "midas_ref.random_midas_state(seed)")
    fixture["last_bias"] = float(state["scratch.output_conv.4.bias"][0])
    fixture["macs"] = mr.conv_macs(net, H, W)[0]
    fixture["intermediates"] = OrderedDict((k, _stats(v)) for k, v in inter.items())
    fixture["threads"] = args.threads
    fixture["forward_seconds_cpu"] = round(t_run, 3)
    fixture["total_seconds"] = round(time.time() - t_start, 3)
    with open(os.path.join(args.out, "fixture.json"), "w") as f:
        json.dump(fixture, f, indent=1)
    print("wrote %s in %.1f s (forward %.1f s); out %.4f..%.4f mean %.4f, %.1f%% > 0" % (
        args.out, time.time() - t_start, t_run, fixture["out_min"], fixture["out_max"],
        fixture["out_mean"], 100 * pos))


if __name__ == "__main__":
    main()
