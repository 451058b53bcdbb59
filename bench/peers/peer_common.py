"""Shared helpers for the dytanvo-bench peers in this folder (onnx_pose.py, ncnn_pose.py).

Protocol (the same as torch_vo.py): a JSON request {threads, height, width, pairs, warmup}
on stdin, one JSON object on stdout. Errors go to stderr with a non-zero exit status."""
import json
import os
import statistics
import sys
import time

REF_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "reference")


def fail(msg, code=2):
    sys.stderr.write("%s: %s\n" % (os.path.basename(sys.argv[0]), msg))
    sys.exit(code)


def require(module, hint):
    """Imports `module` or exits with a message naming the package and how to get it."""
    try:
        return __import__(module)
    except ImportError as e:
        fail("cannot import %s (%s). %s" % (module, e, hint))


SETUP_HINT = ("Run bench/peers/setup_peers.sh and use the interpreter it prints "
              "(build/peers-venv/bin/python).")


def read_request():
    req = json.load(sys.stdin)
    try:
        out = {k: int(req[k]) for k in ("threads", "height", "width", "pairs", "warmup")}
    except (KeyError, TypeError, ValueError) as e:
        fail("bad request %r: %s" % (req, e))
    out["matching"] = bool(req.get("matching", True))
    if out["height"] % 64 or out["width"] % 64:
        fail("height and width must be multiples of 64, got %dx%d" % (out["height"], out["width"]))
    return out


def pose_shape(req):
    """The pose network sees the flow at 1/4 of the network size: [1,5,H/4,W/4]."""
    return (1, 5, req["height"] // 4, req["width"] // 4)


def build_models(with_matcher=False):
    """The PyTorch reference models with the default (random) init, as torch_vo.py uses."""
    torch = require("torch", "The peers export the PyTorch reference models; /usr/bin/python3 "
                    "has Debian's torch (python3-torch). " + SETUP_HINT)
    sys.path.insert(0, REF_DIR)
    from pose_ref import VOFlowRes  # noqa: E402
    torch.manual_seed(0)
    pose = VOFlowRes().eval()
    if not with_matcher:
        return pose, None
    from pwc_ref import PWCDCNet  # noqa: E402
    return pose, PWCDCNet().eval()


def median_ms(fn, warmup, n):
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times), times


def emit(obj):
    json.dump(obj, sys.stdout)
    sys.stdout.write("\n")
