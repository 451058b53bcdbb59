#!/usr/bin/env bash
# Fuzzes the weight-file readers (PyTorch zip/legacy checkpoints, the restricted unpickler and
# safetensors) and the manifest checks with libFuzzer + ASan + UBSan for SECONDS in total
# (default 60), from the test checkpoints and skeletons of every released checkpoint's format.
#
#   scripts/fuzz.sh [SECONDS]
#
# Needs clang-14 and libclang-rt-14-dev, and /usr/bin/python3 with python3-torch for the seed
# corpus (override with DYTANVO_PYTHON). Exits non-zero on any crash, leak or timeout; the
# failing input is left in build-fuzz/artifacts/.
set -euo pipefail

FUZZ_SECONDS=${1:-60}
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD="$ROOT/build-fuzz"
PYTHON=${DYTANVO_PYTHON:-/usr/bin/python3}
JOBS=${FUZZ_BUILD_JOBS:-2}

cmake -S "$ROOT" -B "$BUILD" \
  -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DDYTANVO_WEIGHTS_ONLY=ON -DDYTANVO_BUILD_FUZZERS=ON -DDYTANVO_BUILD_TESTS=OFF \
  -DDYTANVO_PYTHON="$PYTHON" >/dev/null
cmake --build "$BUILD" --target weights_fuzzer -j"$JOBS"

# Seeds, made fresh: the test checkpoints, their safetensors twins, and the bare pickles inside.
SEEDS="$BUILD/seeds"
CORPUS="$BUILD/corpus"
rm -rf "$SEEDS"
mkdir -p "$SEEDS" "$CORPUS" "$BUILD/artifacts"
"$PYTHON" "$ROOT/tests/weights/make_checkpoints.py" "$SEEDS/fixtures"
"$PYTHON" "$ROOT/tests/fuzz/make_release_seeds.py" "$SEEDS/release" >/dev/null
"$PYTHON" - "$SEEDS" <<'PY'
import os, shutil, sys, zipfile
seeds = sys.argv[1]
fixtures = os.path.join(seeds, "fixtures")
release = os.path.join(seeds, "release")
candidates = [(fixtures, n) for n in sorted(os.listdir(fixtures))] + [(release, n) for n in sorted(os.listdir(release))]
for folder, name in candidates:
    src = os.path.join(folder, name)
    # The fixtures' large checkpoints add nothing their small ones do not; the release skeletons
    # (up to ~700 KiB: SegNet's thousands of keys) are all kept.
    if name.endswith(".txt") or (folder == fixtures and os.path.getsize(src) > 65536):
        continue
    if folder == release:
        name = "release_" + name
    shutil.copy(src, os.path.join(seeds, name))
    if zipfile.is_zipfile(src):
        try:
            with zipfile.ZipFile(src) as z:
                for entry in z.namelist():
                    if entry.endswith("data.pkl"):
                        open(os.path.join(seeds, name + ".data.pkl"), "wb").write(z.read(entry))
        except (zipfile.BadZipFile, NotImplementedError, OSError):
            pass
shutil.rmtree(fixtures)
shutil.rmtree(release)
PY

echo "fuzzing for ${FUZZ_SECONDS}s with $(ls "$SEEDS" | wc -l) seeds"
# libFuzzer reports every new input; keep that in a log and show its end (the final stats, or
# the crash report when it fails).
log="$BUILD/fuzz.log"
status=0
"$BUILD/bin/weights_fuzzer" \
  -max_total_time="$FUZZ_SECONDS" -max_len=1048576 -timeout=10 -rss_limit_mb=2048 \
  -print_final_stats=1 -artifact_prefix="$BUILD/artifacts/" \
  "$CORPUS" "$SEEDS" >"$log" 2>&1 || status=$?
tail -n 40 "$log"
exit "$status"
