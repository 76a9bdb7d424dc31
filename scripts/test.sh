#!/usr/bin/env bash
# Installs what is missing, builds everything and runs every test (C++, Python, format, packaging).
# Before the main suite: every libFuzzer target for SPVLOC_FUZZ_SECONDS (default 20) each and
# the ASan + UBSan suite (scripts/fuzz.sh, scripts/sanitize.sh; docs/reliability.md). Set
# SPVLOC_SKIP_FUZZ=1 or SPVLOC_SKIP_SANITIZE=1 to leave them out. ctest's summary closes the run.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
./scripts/build.sh
# The fuzz smoke runs a fixed number of inputs from a fixed seed, so it is reproducible.
if [[ "${SPVLOC_SKIP_FUZZ:-0}" != 1 ]]; then
  SPVLOC_FUZZ_RUNS=${SPVLOC_FUZZ_RUNS:-20000} ./scripts/fuzz.sh all "${SPVLOC_FUZZ_SECONDS:-20}"
fi
if [[ "${SPVLOC_SKIP_SANITIZE:-0}" != 1 ]]; then ./scripts/sanitize.sh; fi
cd build
ctest --output-on-failure -j"$(nproc)"
