"""ONNX Runtime (CPU) peer for dytanvo-bench.

Exports the reference VOFlowRes pose network (tests/reference/pose_ref.py, default random init
as in torch_vo.py) to ONNX with torch.onnx (opset 13; input [1,5,H/4,W/4]) and times it with
ONNX Runtime's CPU execution provider, intra_op_num_threads = threads, inter_op_num_threads = 1.
Then tries the whole PWC-DC matcher (tests/reference/pwc_ref.py, input [1,6,H,W]): its
correlation is plain torch (pad/slice/mul/sum) and its warp is grid_sample, which ONNX has from
opset 16 (GridSample). If that export or run fails, the reason is reported in
"matching_error" and the pose figure still stands.

Reads {threads, height, width, pairs, warmup} (JSON) on stdin; optional "matching": false skips
the matcher. Prints {pose_ms, matching_ms?, pair_ms?, device, version, ...} (JSON). Medians of
`pairs` runs after `warmup` untimed ones, each network timed on its own.
"""
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_common import (SETUP_HINT, build_models, emit, fail, median_ms, pose_shape,  # noqa: E402
                         read_request, require)


def session(ort, path, threads):
    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    return ort.InferenceSession(path, sess_options=so, providers=["CPUExecutionProvider"])


def export(torch, model, example, path, opset):
    with torch.no_grad():
        torch.onnx.export(model, (example,), path, opset_version=opset, input_names=["input"],
                          output_names=["output"], do_constant_folding=True)


def main():
    req = read_request()
    ort = require("onnxruntime", "pip package 'onnxruntime'. " + SETUP_HINT)
    torch = require("torch", SETUP_HINT)
    import numpy as np
    threads, H, W = req["threads"], req["height"], req["width"]
    torch.set_num_threads(threads)  # only the export runs in torch
    want_matching = req["matching"]
    pose, pwc = build_models(with_matcher=want_matching)
    out = {"device": "CPU (ONNX Runtime CPUExecutionProvider, %d intra-op threads)" % threads,
           "version": "onnxruntime %s, torch %s (export)" % (ort.__version__, torch.__version__)}
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory(prefix="dytanvo-onnx-") as tmp:
        pose_path = os.path.join(tmp, "voflowres.onnx")
        x = torch.rand(*pose_shape(req))
        try:
            export(torch, pose, x, pose_path, 13)
        except Exception as e:  # noqa: BLE001
            fail("torch.onnx.export of VOFlowRes failed: %s: %s" % (type(e).__name__, e))
        sess = session(ort, pose_path, threads)
        feed = {"input": rng.random(pose_shape(req), dtype=np.float32)}
        ref = pose(torch.from_numpy(feed["input"])).detach().numpy()
        got = sess.run(None, feed)[0]
        out["pose_max_abs_diff_vs_torch"] = float(np.max(np.abs(got - ref)))
        out["pose_ms"], _ = median_ms(lambda: sess.run(None, feed), req["warmup"], req["pairs"])
        out["pose_opset"] = 13

        if want_matching:
            pwc_path = os.path.join(tmp, "pwcdc.onnx")
            try:
                export(torch, pwc, torch.rand(1, 6, H, W), pwc_path, 16)
                msess = session(ort, pwc_path, threads)
                mfeed = {"input": rng.random((1, 6, H, W), dtype=np.float32)}
                with torch.no_grad():
                    mref = pwc(torch.from_numpy(mfeed["input"])).numpy()
                mgot = msess.run(None, mfeed)[0]
                out["matching_max_abs_diff_vs_torch"] = float(np.max(np.abs(mgot - mref)))
                out["matching_ms"], _ = median_ms(lambda: msess.run(None, mfeed), req["warmup"],
                                                  req["pairs"])
                out["matching_opset"] = 16
                out["pair_ms"] = out["matching_ms"] + out["pose_ms"]
            except Exception as e:  # noqa: BLE001
                msg = str(e).strip().splitlines()
                out["matching_error"] = "%s: %s" % (type(e).__name__, msg[0] if msg else "")
    emit(out)


if __name__ == "__main__":
    main()
