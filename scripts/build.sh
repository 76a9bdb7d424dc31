#!/usr/bin/env bash
# Configures and builds all of spvloc into build/ (binaries in build/bin/): library, CLI, tests,
# examples and the Python module. Extra args go to cmake. `scripts/build.sh --cli` builds only
# the CLI (what scripts/demo.sh needs; the full build later reuses it).
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ "${1:-}" == --cli ]]; then
  shift
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DSPVLOC_BUILD_TESTS=OFF \
    -DSPVLOC_BUILD_EXAMPLES=OFF -DSPVLOC_BUILD_PYTHON=OFF "$@" >/dev/null
  cmake --build build -j"$(nproc)" --target spvloc_cli
else
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DSPVLOC_BUILD_TESTS=ON \
    -DSPVLOC_BUILD_EXAMPLES=ON -DSPVLOC_BUILD_PYTHON=ON "$@" >/dev/null
  cmake --build build -j"$(nproc)"
fi
