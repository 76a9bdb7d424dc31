#!/bin/bash
# Our CNN runtime against PyTorch (eager and frozen TorchScript) on the same weights and inputs,
# 2 threads, side by side: query encoder, one panorama, one (query, pano) pair, 40 cached pairs,
# pose branch on 3, for the mini and paper configurations. Weights and inputs come from the
# python model (python/tools/make_parity.py). Builds in build-bench-nn (or $BUILD_DIR).
# The last line is `ratio: X.XX` = our total ms / frozen TorchScript total ms for one paper query
# against 40 cached panorama features (+ pose on the top 3). BUSY=N runs N single-threaded busy
# loops beside both sides (a shared machine). PRECISION=bf16 runs ours with bf16 GEMM operands
# (--precision bf16) against PyTorch's fp32, and prints how far its outputs lie from fp32's.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${BUILD_DIR:-$root/build-bench-nn}"
threads="${THREADS:-2}"
panos="${PANOS:-40}"
reps="${REPS:-5}"
configs="${CONFIGS:-mini paper}"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DSPVLOC_BUILD_BENCHMARKS=ON \
  -DSPVLOC_BUILD_TESTS=OFF -DSPVLOC_BUILD_TOOLS=OFF -DSPVLOC_BUILD_EXAMPLES=OFF \
  -DSPVLOC_INSTALL=OFF >/dev/null
cmake --build "$build" -j2 --target spvloc_bench_nn >"$build/bench_nn_build.log" 2>&1 ||
  { tail -40 "$build/bench_nn_build.log"; exit 1; }
data="$build/parity"
mkdir -p "$data"
unset OPENBLAS_CORETYPE  # let OpenBLAS pick its AVX-512 kernels (machine-baselines.md section 2)
ratio_file="$(mktemp)"
source "$root/benchmarks/busy_loops.sh"
trap 'stop_busy; rm -f "$ratio_file"' EXIT
start_busy "${BUSY:-0}"
for config in $configs; do
  [ -f "$data/$config.safetensors" ] || PYTHONPATH="$root/python" /usr/bin/python3 \
    "$root/python/tools/make_parity.py" --config "$config" --out "$data" >/dev/null
  ours="$build/ours_$config.txt"
  OMP_NUM_THREADS="$threads" "$build/bin/spvloc_bench_nn" "$config" "$data/$config.safetensors" \
    "$data/${config}_io.safetensors" --panos "$panos" --reps "$reps" \
    --precision "${PRECISION:-fp32}" >"$ours.all"
  grep '_ms ' "$ours.all" >"$ours"
  grep -E '^(precision|bf16_deviation)' "$ours.all"
  SPVLOC_RATIO_FILE="$ratio_file" OMP_NUM_THREADS="$threads" /usr/bin/python3 \
    "$root/benchmarks/compare_torch.py" --config "$config" --dir "$data" --ours "$ours" \
    --panos "$panos" --reps "$reps" --threads "$threads"
  echo
done
if [ -s "$ratio_file" ]; then
  printf 'ratio: %.2f\n' "$(cat "$ratio_file")"
else
  echo "ratio: n/a (the paper configuration was not run)"
fi
