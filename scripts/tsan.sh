#!/usr/bin/env bash
# The tests that call fmloc from several threads of their own at once (a Localizer shared by threads
# with a Trajectory each, a map store shared by readers, the tokenizer, local-feature scoring, one
# language-model client), built with ThreadSanitizer in build-tsan/. OMP_NUM_THREADS=1: the OpenMP
# and oneDNN kernels run single-threaded, since libgomp and oneDNN are not instrumented and their
# own synchronization would be invisible to TSan; the threads under test are the tests' own.
# scripts/tsan.supp names the one uninstrumented library whose false reports are suppressed.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build-tsan -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g1" -DFMLOC_TSAN=ON \
  -DFMLOC_BUILD_BENCH=OFF ${FMLOC_SHARED_DIR:+-DFMLOC_SHARED_DIR="$FMLOC_SHARED_DIR"} >/dev/null
cmake --build build-tsan --target fmloc_tests
filter='*Thread*:*Concurrent*'
OMP_NUM_THREADS=1 TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$(pwd)/scripts/tsan.supp" \
  FMLOC_SHARED_DIR="${FMLOC_SHARED_DIR:-$(pwd)/../shared}" build-tsan/tests/fmloc_tests --gtest_filter="$filter"
