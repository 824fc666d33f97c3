#!/usr/bin/env bash
# Builds fmloc (Release) in build/ and runs the whole test suite. Installs the Debian packages the
# build needs first if any is missing (as root; as another user it prints the apt-get line to run
# as root). Reference data: ../shared, or FMLOC_SHARED_DIR=/path/to/shared.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release ${FMLOC_SHARED_DIR:+-DFMLOC_SHARED_DIR="$FMLOC_SHARED_DIR"}
cmake --build build
ctest --test-dir build --output-on-failure -j2
