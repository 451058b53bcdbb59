#!/usr/bin/env bash
# Times the DytanVO networks on our Vulkan runtime and on the peers in one run, with the same
# thread count and request, and prints one table with ratios ours/peer:
#   ours        build/bin/dytanvo-bench (Vulkan; here lavapipe), LP_NUM_THREADS = THREADS
#   PyTorch     bench/peers/torch_vo.py through dytanvo-bench --peers (CPU)
#   ONNX Rt     bench/peers/onnx_pose.py (CPUExecutionProvider; pose + whole matcher)
#   ncnn        bench/peers/ncnn_pose.py (ncnn's Vulkan backend on the same device; pose only)
# Usage: bench/peers/run_peers.sh [THREADS]      (default 2)
#   SIZE=HxW (default 448x640)  PAIRS=N (default 3)  WARMUP=N (default 1)
#   BENCH=path/to/dytanvo-bench (default build/bin/dytanvo-bench)  OUT=dir for the raw JSON
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
threads=${1:-2}
size=${SIZE:-448x640}
pairs=${PAIRS:-3}
warmup=${WARMUP:-1}
bench=${BENCH:-$repo/build/bin/dytanvo-bench}
out=${OUT:-$(mktemp -d -t dytanvo-peers-XXXXXX)}
mkdir -p "$out"
export LP_NUM_THREADS=$threads

[ -x "$bench" ] || { echo "run_peers: $bench not built (cmake --build build)" >&2; exit 1; }
py=$("$repo/bench/peers/setup_peers.sh" | tail -n 1)

H=${size%x*}
W=${size#*x}
req=$(printf '{"threads": %d, "height": %d, "width": %d, "pairs": %d, "warmup": %d}' \
  "$threads" "$H" "$W" "$pairs" "$warmup")
echo "run_peers: request $req, LP_NUM_THREADS=$LP_NUM_THREADS, raw results in $out" >&2

echo "run_peers: dytanvo-bench --peers (ours + PyTorch)" >&2
"$bench" --threads "$threads" --size "$size" --pairs "$pairs" --warmup "$warmup" --peers \
  --json "$out/ours.json" > "$out/ours.txt"
echo "run_peers: ONNX Runtime" >&2
echo "$req" | "$py" "$repo/bench/peers/onnx_pose.py" > "$out/onnx.json" 2> "$out/onnx.err" ||
  { echo "run_peers: onnx_pose.py failed:" >&2; tail -n 5 "$out/onnx.err" >&2; echo '{}' > "$out/onnx.json"; }
echo "run_peers: ncnn" >&2
echo "$req" | "$py" "$repo/bench/peers/ncnn_pose.py" > "$out/ncnn.json" 2> "$out/ncnn.err" ||
  { echo "run_peers: ncnn_pose.py failed:" >&2; tail -n 5 "$out/ncnn.err" >&2; echo '{}' > "$out/ncnn.json"; }

"$py" - "$out" <<'EOF'
import json, os, sys
d = sys.argv[1]
load = lambda n: json.load(open(os.path.join(d, n)))
ours, onnx, ncnn = load("ours.json"), load("onnx.json"), load("ncnn.json")
st = ours["stages"]
pose_key = next((k for k in st if k.startswith("pose")), None)
rows = [("matching (PWC-DC)", st.get("matching", {}), "matching_ms", "matching_ms", None),
        ("pose (VOFlowRes)", st.get(pose_key, {}), "pose_ms", "pose_ms", "pose_ms"),
        ("ncnn pose, fp16 mode", None, None, None, "pose_fp16_ms"),
        ("frame pair, 1 iteration (wall)", st.get("end to end, 1 iteration (wall)", {}),
         "pair_ms", "pair_ms", None)]


def cell(v, base):
    if v is None:
        return "%17s" % "n/a"
    if base is None:
        return "%9.1f        " % v
    return "%9.1f (%5.2fx)" % (v, base / v)


print("%s, %d threads (LP_NUM_THREADS=%s), size %s, median of %s after %s warm-up"
      % ("DytanVO peers", ours["threads"], os.environ.get("LP_NUM_THREADS"), ours["size"],
         os.environ.get("PAIRS", "3"), os.environ.get("WARMUP", "1")))
print("%-31s %9s %17s %17s %17s" % ("network", "ours ms", "PyTorch ms", "ONNX Rt ms", "ncnn ms"))
print("%-31s %9s %17s %17s %17s" % ("", "", "(ours/peer)", "(ours/peer)", "(ours/peer)"))
for name, o, tk, ok, nk in rows:
    base = o.get("median_ms") if o else None
    print("%-31s %9s %s %s %s" % (
        name, "%9.1f" % base if base is not None else "n/a",
        cell(o.get("torch_ms") if o else None, base),
        cell(onnx.get(ok) if ok else None, base),
        cell(ncnn.get(nk) if nk else None,
             base if base is not None else (st.get(pose_key, {}).get("median_ms")))))
print()
print("ours:         %s, driver %s, commit %s (pose row: stage '%s', device time)"
      % (ours["device"], ours["driver"], ours.get("commit"), pose_key))
print("PyTorch:      CPU, torch.set_num_threads(%d) (bench/peers/torch_vo.py)" % ours["threads"])
print("ONNX Runtime: %s; %s" % (onnx.get("device", "failed"), onnx.get("version", "")))
if "matching_error" in onnx:
    print("              matcher not measured: %s" % onnx["matching_error"])
print("ncnn:         backend %s, device %s; %s" % (ncnn.get("backend", "failed"),
      ncnn.get("device", ""), ncnn.get("version", "")))
print("              fp32 (fp16 storage/arithmetic off) unless marked; matcher %s"
      % ncnn.get("matching", "not measured"))
EOF
