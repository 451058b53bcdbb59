"""Smoke check of `dytanvo-bench --peers --rounds`: it runs at a small size with the validation
layer on, exits 0 with no validation message, and its JSON holds each round's medians for our
runtime and PyTorch and, per network, the median of the per-round speedups (recomputed here).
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


def check_midas(binary, work, env):
    out = os.path.join(work, "bench_midas.json")
    p = subprocess.run([binary, "--threads", "2", "--size", "320x576", "--pairs", "1", "--warmup", "0", "--peers",
                        "--midas", "--midas-size", "64x96", "--json", out], capture_output=True, text=True, env=env)
    print(p.stdout)
    check(p.returncode == 0, "dytanvo-bench --midas exits 0 (stderr: %s)" % p.stderr.strip()[-400:])
    if p.returncode != 0:
        return
    m = json.load(open(out)).get("midas", {})
    check(m.get("median_ms", 0) > 0 and m.get("torch_ms", 0) > 0, "midas: our time and PyTorch's")
    check(abs(m.get("macs", 0) - 181.026e9 * (64 * 96) / (448 * 576)) < 0.01 * 181.026e9 * (64 * 96) / (448 * 576),
          "midas: the spec's multiply-adds, scaled to 64x96")
    check(m.get("weight_bytes", 0) > 4 * 105e6 and m.get("activation_bytes", 0) > 0, "midas: weight and activation bytes")
    check("midas 64x96" in p.stdout, "midas row in the table")


if __name__ == "__main__":
    main()
    finish()
