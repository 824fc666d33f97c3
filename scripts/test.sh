#!/usr/bin/env bash
# Builds fmloc (Release) in build/ and runs the whole test suite: the C++ tests with ctest, then the
# Python package's with pytest. Installs the Debian packages the build needs first if any is missing
# (as root; as another user it prints the apt-get line to run as root). Reference data: ../shared,
# or FMLOC_SHARED_DIR=/path/to/shared.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
# Debian's Python (/usr/bin/python3, whose numpy and pytest install-deps.sh installs) builds the
# Python package's module in build/python; pytest runs its tests on it after the C++ suite.
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DFMLOC_PYTHON=ON -DPython_EXECUTABLE=/usr/bin/python3 \
  ${FMLOC_SHARED_DIR:+-DFMLOC_SHARED_DIR="$FMLOC_SHARED_DIR"}
cmake --build build
ctest --test-dir build --output-on-failure -j2
PYTHONPATH=build/python /usr/bin/python3 -m pytest -q -p no:cacheprovider python/tests
