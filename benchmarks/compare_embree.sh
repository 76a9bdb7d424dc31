#!/bin/bash
# Our BVH against Embree 3 on the same 128x256 semantic panoramas, same rays, same 2 threads.
# Builds in its own folder (build-bench-render, or $BUILD_DIR); the last line is `ratio: X.XX`
# (our median ms / Embree's best median ms). Needs libembree-dev (benchmark-only dependency).
# Installs libembree-dev through scripts/install-deps.sh when it is missing.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
SPVLOC_WITH_EMBREE=1 "$root/scripts/install-deps.sh"
build="${BUILD_DIR:-$root/build-bench-render}"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DSPVLOC_BUILD_BENCHMARKS=ON \
  -DSPVLOC_BUILD_TESTS=OFF -DSPVLOC_BUILD_TOOLS=OFF -DSPVLOC_BUILD_EXAMPLES=OFF \
  -DSPVLOC_INSTALL=OFF >/dev/null
if ! grep -q spvloc_bench_render_embree "$build/Makefile" 2>/dev/null &&
  ! cmake --build "$build" --target help 2>/dev/null | grep -q spvloc_bench_render_embree; then
  echo "error: CMake found no Embree 3 (libembree-dev) for spvloc_bench_render_embree" >&2
  exit 1
fi
cmake --build "$build" -j2 --target spvloc_bench_render_embree >/dev/null
OMP_NUM_THREADS="${THREADS:-2}" "$build/bin/spvloc_bench_render_embree" "$@"
