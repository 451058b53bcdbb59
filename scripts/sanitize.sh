#!/usr/bin/env bash
# Builds everything that needs no Vulkan (the checkpoint readers, weights_tool, the input, output
# and evaluation libraries) with AddressSanitizer + UndefinedBehaviorSanitizer into
# build-sanitize/, and runs their unit tests there; then the runtime and every op with its
# Vulkan suite (op_tests, on lavapipe with the validation layer) into build-sanitize-vulkan/.
# Any memory error, leak or undefined behaviour fails the run. lavapipe's JIT-compiled shaders
# are not instrumented (the host side that feeds them is); its driver and the layers are kept
# loaded (tests/support/keep_loaded.c) so that LeakSanitizer sees what their globals hold.
# The networks' and the command's suites do not run here (their fixtures take the PyTorch
# reference minutes to make).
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

VK_BUILD="$ROOT/build-sanitize-vulkan"
cmake -S "$ROOT" -B "$VK_BUILD" -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DDYTANVO_SANITIZE=ON -DDYTANVO_PYTHON="$PYTHON" >/dev/null
cmake --build "$VK_BUILD" -j"$(nproc)" --target op_tests
clang-14 -shared -fPIC -O2 -o "$VK_BUILD/keep_loaded.so" "$ROOT/tests/support/keep_loaded.c"
DYTANVO_VALIDATION=1 LD_PRELOAD="$VK_BUILD/keep_loaded.so" "$VK_BUILD/bin/op_tests" --gtest_brief=1
