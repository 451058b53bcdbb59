"""Smoke check of `dytanvo-bench --peers --rounds`: it runs at a small size with the validation
layer on, exits 0 with no validation message, and its JSON holds each round's medians for our
runtime and PyTorch and, per network, the median of the per-round speedups (recomputed here);
then --midas, --vcn and --loop (the whole pair at 2 passes) with their PyTorch peers.
Times are never asserted: only that they were measured.

Usage: check_bench.py DYTANVO_BENCH_BINARY WORK_DIR"""
import json
import os
import statistics
import subprocess
import sys

from smoke import check, finish


def main():
    binary, work = sys.argv[1:3]
    os.makedirs(work, exist_ok=True)
    out = os.path.join(work, "bench.json")
    env = dict(os.environ, DYTANVO_VALIDATION="1")
    p = subprocess.run([binary, "--threads", "2", "--size", "320x576", "--pairs", "1", "--warmup", "1", "--peers",
                        "--rounds", "2", "--json", out], capture_output=True, text=True, env=env)
    print(p.stdout)
    check(p.returncode == 0, "dytanvo-bench exits 0 (stderr: %s)" % p.stderr.strip()[-400:])
    check("[vulkan validation]" not in p.stderr, "no validation message")
    if p.returncode != 0:
        return
    result = json.load(open(out))
    check(isinstance(result.get("huge_pages"), bool), "says whether device buffers are in huge pages")
    check(result.get("winograd_position_group") in (1, 2, 4), "says the Winograd position sets")
    rounds = result.get("rounds", [])
    check(len(rounds) == 2, "two rounds recorded")
    keys = ("matching_ms", "pose_ms", "pair_ms")
    for r in rounds:
        for side in ("ours", "torch"):
            check(all(r.get(side, {}).get(k, 0) > 0 for k in keys), "%s medians of a round are positive" % side)
    speedups = result.get("paired_speedup", {})
    for label, key in (("matching", "matching_ms"), ("pose1", "pose_ms"), ("end to end, 1 iteration", "pair_ms")):
        want = [r["torch"][key] / r["ours"][key] for r in rounds]
        got = speedups.get(label, {})
        check(got.get("rounds") is not None and all(abs(a - b) < 1e-9 for a, b in zip(got["rounds"], want)),
              label + ": per-round speedups are PyTorch's time over ours")
        check(abs(got.get("median", -1) - statistics.median(want)) < 1e-9, label + ": their median")
    for stage in ("matching", "pose1", "end to end, 1 iteration (wall)"):
        check(result["stages"].get(stage, {}).get("torch_ms", 0) > 0, stage + ": PyTorch's time beside ours")
    check_midas(binary, work, env)
    check_vcn(binary, work, env)
    check_loop(binary, work, env)


def check_stage(binary, work, env, network, size, spec_macs, spec_size, min_weight_bytes, macs_rtol):
    """dytanvo-bench --NETWORK at SIZE: its row, PyTorch's time, the spec's multiply-adds scaled
    from SPEC_SIZE by area, and its memory."""
    out = os.path.join(work, "bench_%s.json" % network)
    p = subprocess.run([binary, "--threads", "2", "--size", "320x576", "--pairs", "1", "--warmup", "0", "--peers",
                        "--" + network, "--%s-size" % network, size, "--json", out], capture_output=True, text=True, env=env)
    print(p.stdout)
    check(p.returncode == 0, "dytanvo-bench --%s exits 0 (stderr: %s)" % (network, p.stderr.strip()[-400:]))
    if p.returncode != 0:
        return
    m = json.load(open(out)).get(network, {})
    check(m.get("median_ms", 0) > 0 and m.get("torch_ms", 0) > 0, network + ": our time and PyTorch's")
    h, w = (int(v) for v in size.split("x"))
    want = spec_macs * (h * w) / (spec_size[0] * spec_size[1])
    check(abs(m.get("macs", 0) - want) < macs_rtol * want, "%s: the spec's multiply-adds, scaled to %s (%.4g, want %.4g)"
          % (network, size, m.get("macs", 0), want))
    check(m.get("weight_bytes", 0) > min_weight_bytes and m.get("activation_bytes", 0) > 0,
          network + ": weight and activation bytes")
    check("%s %s" % (network, size) in p.stdout, network + " row in the table")


def check_midas(binary, work, env):
    check_stage(binary, work, env, "midas", "64x96", 181.026e9, (448, 576), 4 * 105e6, 0.01)


# segnet.md §8: forward_VCN is 116.2 GMAC at 576x768, all but the fixed-size pooling paths in
# proportion to the area; 9.8 M used parameters.
def check_vcn(binary, work, env):
    check_stage(binary, work, env, "vcn", "128x192", 116.2e9, (576, 768), 4 * 9.8e6, 0.02)


def check_loop(binary, work, env):
    """dytanvo-bench --loop at 2 passes on small raw frames: the pair's stages (VCN and MiDaS once,
    a segmentation pass between the pose passes), its memory and the PyTorch pipeline's times."""
    out = os.path.join(work, "bench_loop.json")
    p = subprocess.run([binary, "--threads", "2", "--size", "320x576", "--pairs", "1", "--warmup", "0", "--peers",
                        "--loop", "--loop-raw", "160x120", "--loop-iterations", "2", "--json", out],
                       capture_output=True, text=True, env=env)
    print(p.stdout)
    check(p.returncode == 0, "dytanvo-bench --loop exits 0 (stderr: %s)" % p.stderr.strip()[-400:])
    if p.returncode != 0:
        return
    loop = json.load(open(out)).get("loop", [])
    check(len(loop) == 1 and loop[0].get("iterations") == 2, "one entry, 2 passes")
    if len(loop) != 1:
        return
    r = loop[0]
    stages = r.get("stages", {})
    check(all(stages.get(k, 0) > 0 for k in ("matching", "segmentation inputs", "pose1", "segmentation1", "pose2")),
          "--loop: matching, segmentation inputs, pose1, segmentation1, pose2 timed: %s" % sorted(stages))
    check(r.get("pair_ms", 0) > 0 and r.get("device_bytes", 0) > r.get("weight_bytes", 0) > 0,
          "--loop: the pair's time and device memory")
    torch = r.get("torch", {})
    check(all(torch.get(k, 0) > 0 for k in ("pair_ms", "matching_ms", "vcn_ms", "midas_ms", "loop_ms")),
          "--loop: the PyTorch pipeline's pair, matching, VCN, MiDaS and loop times")
    check("2 passes: pair" in p.stdout, "--loop row in the output")


if __name__ == "__main__":
    main()
    finish()
