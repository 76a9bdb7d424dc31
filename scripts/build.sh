#!/usr/bin/env bash
# Configures and builds spvloc into build/ (binaries in build/bin/). Extra args go to cmake.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DSPVLOC_BUILD_PYTHON=ON "$@" >/dev/null
cmake --build build -j"$(nproc)"
