"""ncnn peer for dytanvo-bench: the reference VOFlowRes pose network in ncnn's Vulkan backend on
the same Vulkan device as ours (here Mesa lavapipe; LP_NUM_THREADS = threads).

The model (tests/reference/pose_ref.py, default random init as in torch_vo.py) is traced with
torch.jit.trace and converted with pnnx (PyPI `pnnx`) to ncnn's param/bin with fp32 weights.
Timed with opt.use_vulkan_compute = True, num_threads = threads, and fp16 storage/arithmetic
OFF, so that it computes in fp32 like our runtime ("pose_ms"); ncnn's default fp16 mode is
timed too ("pose_fp16_ms"). Each timed run is one Extractor: upload, the network, download.
If ncnn finds no Vulkan device, it says so on stderr and times ncnn's CPU backend instead,
labelled "backend": "cpu (fallback: ...)".

Reads {threads, height, width, pairs, warmup} (JSON) on stdin; prints
{pose_ms, pose_fp16_ms, backend, device, version, ...} (JSON).
"""
import os
import subprocess
import sys
import tempfile

# Tried by hand with pnnx 20261020 on pwc_ref.PWCDCNet at 448x640: the correlation (pad, crop,
# mul, sum) and grid_sample convert, but the warp's validity mask (m[m < 0.9999] = 0;
# m[m > 0] = 1) becomes torch.lt / torch.gt / Tensor.index_put, which ncnn has no layers for, so
# load_param fails ("layer torch.lt not exists or registered").
MATCHING_NOTE = ("not measured: pnnx converts the reference matcher's warp mask to torch.lt/"
                 "torch.gt/Tensor.index_put, which ncnn cannot load")


def main():
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from peer_common import (SETUP_HINT, build_models, emit, fail, median_ms, pose_shape,
                             read_request, require)
    req = read_request()
    threads = req["threads"]
    # lavapipe reads LP_NUM_THREADS when the Vulkan device is created: set it before ncnn starts.
    os.environ.setdefault("LP_NUM_THREADS", str(threads))
    ncnn = require("ncnn", "pip package 'ncnn'. " + SETUP_HINT)
    pnnx = require("pnnx", "pip package 'pnnx' (converts the TorchScript trace to ncnn). " + SETUP_HINT)
    torch = require("torch", SETUP_HINT)
    import numpy as np
    torch.set_num_threads(threads)

    gpu_count = ncnn.get_gpu_count()
    use_vulkan = gpu_count > 0
    if use_vulkan:
        device = ncnn.get_gpu_info(0).device_name()
        backend = "vulkan"
    else:
        why = "ncnn.get_gpu_count() == 0: ncnn found no Vulkan device"
        sys.stderr.write("ncnn_pose.py: %s; timing ncnn's CPU backend instead\n" % why)
        device = "CPU (ncnn, %d threads)" % threads
        backend = "cpu (fallback: %s)" % why

    pose, _ = build_models()
    shape = pose_shape(req)
    with tempfile.TemporaryDirectory(prefix="dytanvo-ncnn-") as tmp:
        pt = os.path.join(tmp, "pose.pt")
        with torch.no_grad():
            torch.jit.trace(pose, (torch.rand(*shape),)).save(pt)
        cmd = [pnnx.EXEC_PATH, pt, "inputshape=[%s]" % ",".join(map(str, shape)), "fp16=0"]
        r = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True)
        param, binf = os.path.join(tmp, "pose.ncnn.param"), os.path.join(tmp, "pose.ncnn.bin")
        if r.returncode != 0 or not os.path.exists(param):
            fail("pnnx failed (%s): %s" % (" ".join(cmd), (r.stderr or r.stdout)[-2000:]))

        x = np.random.default_rng(0).random(shape, dtype=np.float32)
        with torch.no_grad():
            ref = pose(torch.from_numpy(x)).numpy().reshape(-1)

        def time_net(fp16):
            net = ncnn.Net()
            net.opt.use_vulkan_compute = use_vulkan
            net.opt.num_threads = threads
            net.opt.use_fp16_packed = fp16
            net.opt.use_fp16_storage = fp16
            net.opt.use_fp16_arithmetic = fp16
            net.opt.use_bf16_storage = False
            if use_vulkan:
                net.set_vulkan_device(0)
            if net.load_param(param) != 0 or net.load_model(binf) != 0:
                fail("ncnn could not load the converted model")
            inp = ncnn.Mat(x[0]).clone()  # [5,h,w]

            def run():
                ex = net.create_extractor()
                ex.input("in0", inp)
                rc, out = ex.extract("out0")
                if rc != 0:
                    fail("ncnn extract failed with %d" % rc)
                return np.array(out).reshape(-1)

            diff = float(np.max(np.abs(run() - ref)))
            ms, _ = median_ms(run, req["warmup"], req["pairs"])
            net.clear()
            return ms, diff

        out = {"backend": backend, "device": device, "threads": threads,
               "lp_num_threads": os.environ.get("LP_NUM_THREADS"),
               "version": "ncnn %s, pnnx %s, torch %s (trace)" % (
                   ncnn.__version__, _pkg_version("pnnx"), torch.__version__)}
        out["matching"] = MATCHING_NOTE
        out["pose_ms"], out["pose_max_abs_diff_vs_torch"] = time_net(False)
        out["pose_fp16_ms"], out["pose_fp16_max_abs_diff_vs_torch"] = time_net(True)
    emit(out)


def _pkg_version(name):
    try:
        from importlib.metadata import version
        return version(name)
    except Exception:  # noqa: BLE001
        return "?"


if __name__ == "__main__":
    main()
