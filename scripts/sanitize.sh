#!/usr/bin/env bash
# Builds everything that needs no Vulkan (the checkpoint readers, weights_tool, the input, output
# and evaluation libraries) with AddressSanitizer + UndefinedBehaviorSanitizer into
# build-sanitize/, and runs their unit tests there: any memory error, leak or undefined
# behaviour fails the run. The Vulkan suites run without sanitizers: lavapipe's JIT-compiled
# shaders and its worker threads are outside what ASan can follow.
#
#   scripts/sanitize.sh
#
# Needs clang-14 and libclang-rt-14-dev (scripts/setup.sh installs them).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD="$ROOT/build-sanitize"
PYTHON=${DYTANVO_PYTHON:-/usr/bin/python3}

cmake -S "$ROOT" -B "$BUILD" -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DDYTANVO_WEIGHTS_ONLY=ON -DDYTANVO_SANITIZE=ON -DDYTANVO_PYTHON="$PYTHON" >/dev/null
cmake --build "$BUILD" -j"$(nproc)"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
ctest --test-dir "$BUILD" --output-on-failure -j"$(nproc)" --timeout 600
