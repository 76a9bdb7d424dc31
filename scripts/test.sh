#!/usr/bin/env bash
# Installs what is missing, builds everything and runs every test (C++, Python, format, packaging).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
./scripts/build.sh
cd build
ctest --output-on-failure -j"$(nproc)"
