#!/usr/bin/env bash
# Sets up (scripts/setup.sh), then runs the PyTorch reference self-checks, a bounded fuzz run of
# the checkpoint readers, the host-side unit tests under ASan + UBSan, and the whole ctest suite
# on the chosen Vulkan device (lavapipe on a machine without a GPU) with the validation layer on.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
export XDG_CACHE_HOME="${XDG_CACHE_HOME:-$PWD/build/cache}"  # pipeline cache, kept per checkout

echo "== PyTorch reference model self-checks"
/usr/bin/python3 tests/reference/test_reference_models.py
/usr/bin/python3 tests/reference/test_midas_ref.py
/usr/bin/python3 tests/reference/test_segnet_ref.py
/usr/bin/python3 tests/reference/test_segnet_head_ref.py

echo "== fuzzing the checkpoint readers"
scripts/fuzz.sh "${DYTANVO_FUZZ_SECONDS:-60}"

echo "== AddressSanitizer + UndefinedBehaviorSanitizer: the host-side unit tests"
scripts/sanitize.sh

echo "== ctest"
ctest --test-dir build --output-on-failure -j"$(nproc)" --timeout 900
