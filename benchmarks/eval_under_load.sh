#!/usr/bin/env bash
# `spvloc eval` on one test set alone and beside busy processes: how the runtime degrades when
# the machine is shared (benchmarks/README.md, docs/runtime.md "Threads").
# Prints per binary the median wall time of REPS runs alone and beside BUSY single-threaded busy
# loops, and closes with `ratio: X.XX` (loaded / alone, first binary). With one busy process on
# 2 cores a fair share gives 1.5.
#   benchmarks/eval_under_load.sh [SPVLOC_BINARY...]   (default build/bin/spvloc)
# Env: MODEL (models/spvloc-mini.safetensors), HOMES (4 generated homes, seeds 50000000…),
# REPS (3), BUSY (1), THREADS (unset: the binary's default), PROTOCOL (paper).
set -euo pipefail
cd "$(dirname "$0")/.."
binaries=("$@")
((${#binaries[@]})) || binaries=(build/bin/spvloc)
[[ -x build/bin/spvloc ]] || scripts/build.sh --cli
model=${MODEL:-models/spvloc-mini.safetensors} reps=${REPS:-3} busy=${BUSY:-1}
data=build/bench-eval
scripts/make_testset.sh 50000000 "$data" "${HOMES:-4}" >/dev/null
args=(eval --testset "$data/testset_90_10_10" --model "$model" --protocol "${PROTOCOL:-paper}")
[[ -n "${THREADS:-}" ]] && args+=(--threads "$THREADS")

# Median wall seconds of REPS runs of `$1 eval ...`.
median_seconds() {
  local times=() t0 t1
  for ((r = 0; r < reps; ++r)); do
    t0=$(date +%s.%N)
    "$1" "${args[@]}" >/dev/null 2>&1
    t1=$(date +%s.%N)
    times+=("$(awk "BEGIN { print $t1 - $t0 }")")
  done
  printf '%s\n' "${times[@]}" | sort -g | sed -n "$(((reps + 1) / 2))p"
}

source benchmarks/busy_loops.sh
trap stop_busy EXIT

echo "queries: $(($(wc -l <"$data/testset_90_10_10/testset.csv") - 1)), load before: $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) CPUs, threads: ${THREADS:-default}"
ratio=
for bin in "${binaries[@]}"; do
  alone=$(median_seconds "$bin")
  start_busy "$busy"
  loaded=$(median_seconds "$bin")
  stop_busy
  r=$(awk "BEGIN { print $loaded / $alone }")
  printf '%s: alone %.2f s, beside %d busy %.2f s, loaded/alone %.2f\n' "$bin" "$alone" "$busy" \
    "$loaded" "$r"
  [[ -n "$ratio" ]] || ratio=$r
done
printf 'ratio: %.2f\n' "$ratio"
