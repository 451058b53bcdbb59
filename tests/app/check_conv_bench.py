"""Smoke check of `dytanvo-conv-bench --versus` and `--versus-env`: two variants of a small layer
run in one process with the validation layer on, exit 0 with no validation message, and the JSON
holds both variants' times, their time per kind of dispatch (summing to about the total) and the
per-turn ratio. A malformed --versus-env is refused with a message. Times are never asserted:
only that they were measured.

Usage: check_conv_bench.py DYTANVO_CONV_BENCH_BINARY WORK_DIR"""
import json
import os
import subprocess
import sys

from smoke import check, finish


def run(binary, args, out):
    env = dict(os.environ, DYTANVO_VALIDATION="1")
    p = subprocess.run([binary, "--threads", "2", "--only", "conv6b", "--iterations", "3", "--json", out] + args,
                       capture_output=True, text=True, env=env)
    print(p.stdout)
    check(p.returncode == 0, " ".join(args) + ": exits 0 (stderr: %s)" % p.stderr.strip()[-400:])
    check("[vulkan validation]" not in p.stderr, " ".join(args) + ": no validation message")
    return json.load(open(out)) if p.returncode == 0 else None


def check_layer(result, a_name, b_name, b_kinds):
    check(isinstance(result.get("huge_pages"), bool), "says whether device buffers are in huge pages")
    check(result.get("winograd_position_group") in (1, 2, 4), "says the Winograd position sets")
    check(result["a"] == a_name and result["b"] == b_name, "variants named %s and %s" % (a_name, b_name))
    layers = result["layers"]
    check(len(layers) == 1 and layers[0]["name"] == "conv6b", "one layer, conv6b")
    row = layers[0]
    for side in ("a", "b"):
        check(row[side + "_ms_median"] > 0 and row[side + "_ms_min"] > 0, side + ": times measured")
    check(set(row["b_kinds_ms"]) == b_kinds, "B's kinds of dispatch: %s" % sorted(row["b_kinds_ms"]))
    check(row["paired_ratio"] > 0, "per-turn ratio measured")


def main():
    binary, work = sys.argv[1:3]
    os.makedirs(work, exist_ok=True)
    out = os.path.join(work, "versus.json")
    result = run(binary, ["--winograd", "4", "--versus", "0"], out)
    if result:
        check_layer(result, "F(4x4)", "direct", {"conv2d"})
        a_kinds = result["layers"][0]["a_kinds_ms"]
        check(set(a_kinds) == {"winograd_in", "winograd_gemm", "winograd_out"}, "A's kinds: %s" % sorted(a_kinds))
    result = run(binary, ["--versus-env", "DYTANVO_CONV_PIX=4"], out)
    if result:
        check_layer(result, "direct", "direct with DYTANVO_CONV_PIX=4", {"conv2d"})
    p = subprocess.run([binary, "--versus-env", "CONV_PIX"], capture_output=True, text=True)
    check(p.returncode != 0 and "DYTANVO_NAME=VALUE" in p.stderr, "a malformed --versus-env is refused")


if __name__ == "__main__":
    main()
    finish()
