#!/usr/bin/env bash
# Two builds side by side on a shared, noisy machine: runs the same benchmark from two build
# folders at the same time, each pinned to its own core with one thread, swapping the cores
# every round, and prints each round's time ratio new/base. Interference from other tenants hits
# both runs alike, so the ratio is far steadier than alternating whole runs (whose times varied
# by +-25 % on the 2-core CI machine).
#
# Usage: bench/compare_builds.sh BASE_BIN_DIR NEW_BIN_DIR ROUNDS BENCH [ARGS...]
#   BENCH: dytanvo-conv-bench (compares its "total" line) or dytanvo-bench (its "matching" and
#   "pose1" medians, and "vcn" and "midas" where ARGS ask for them); ARGS go to both (not
#   --threads: each run gets one thread).
# A base build of an older commit:
#   git worktree add /tmp/base COMMIT
#   cmake -S /tmp/base -B /tmp/base/build -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF
#   cmake --build /tmp/base/build -j2 --target dytanvo-bench dytanvo-conv-bench
set -euo pipefail
if [ $# -lt 4 ]; then
  sed -n '2,15p' "$0" >&2
  exit 2
fi
base=$1 new=$2 rounds=$3 bench=$4
shift 4
case "$bench" in
  dytanvo-conv-bench) stages="total" ;;
  dytanvo-bench)
    stages="matching pose1"
    for a in "$@"; do
      case "$a" in --vcn) stages+=" vcn" ;; --midas) stages+=" midas" ;; esac
    done ;;
  *) echo "compare_builds.sh: BENCH must be dytanvo-conv-bench or dytanvo-bench, not '$bench'" >&2; exit 2 ;;
esac
for dir in "$base" "$new"; do
  [ -x "$dir/$bench" ] || { echo "compare_builds.sh: no executable $dir/$bench" >&2; exit 2; }
done
[ "$(nproc)" -ge 2 ] || { echo "compare_builds.sh: needs 2 cores" >&2; exit 2; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

# The median column of a stage: conv-bench's total is "total GMAC ms GFLOP/s", dytanvo-bench's
# rows are "name median min max ...", its vcn and midas rows "name HxW median min max ...".
stage_ms() {
  awk -v s="$2" '$1 == s { print (s == "total" || s == "vcn" || s == "midas" ? $3 : $2); exit }' "$1"
}

for i in $(seq "$rounds"); do
  core_base=$((i % 2)) core_new=$(((i + 1) % 2))
  taskset -c "$core_base" "$base/$bench" --threads 1 "$@" > "$out/base.txt" 2>&1 &
  pid_base=$!
  taskset -c "$core_new" "$new/$bench" --threads 1 "$@" > "$out/new.txt" 2>&1 &
  pid_new=$!
  wait "$pid_base" || { echo "base run failed:" >&2; tail -5 "$out/base.txt" >&2; exit 1; }
  wait "$pid_new" || { echo "new run failed:" >&2; tail -5 "$out/new.txt" >&2; exit 1; }
  line="round $i:"
  for s in $stages; do
    b=$(stage_ms "$out/base.txt" "$s") n=$(stage_ms "$out/new.txt" "$s")
    line+=$(awk -v s="$s" -v b="$b" -v n="$n" 'BEGIN { printf "  %s base %.1f ms, new %.1f ms, new/base %.3f", s, b, n, n / b }')
  done
  echo "$line"
done
