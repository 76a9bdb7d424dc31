#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang + ASan + UBSan) into build-fuzz/ and runs them.
#   scripts/fuzz.sh TARGET SECONDS     one target (s3d zind safetensors reference_cache image csv)
#   scripts/fuzz.sh all SECONDS        every target, SECONDS each, $(nproc) at a time
# Each run first replays tests/fixtures/regressions/TARGET/* (inputs that once crashed), then fuzzes
# from the committed seeds fuzz/corpus/TARGET plus the corpus grown by earlier runs
# (build-fuzz/corpus/TARGET). A crash, leak, timeout (>10 s per input) or sanitizer report
# fails the run; the input is saved to build-fuzz/artifacts/TARGET/.
# Environment: SPVLOC_FUZZ_BUILD (build dir, default build-fuzz), SPVLOC_FUZZ_JOBS (default nproc),
# SPVLOC_FUZZ_RUNS (run exactly that many inputs from SPVLOC_FUZZ_SEED, default 1, instead of
# SECONDS: reproducible; SECONDS x 10 stays a time limit).
set -euo pipefail
cd "$(dirname "$0")/.."
targets=(s3d zind safetensors reference_cache image csv)
if [[ $# -ne 2 || ! "$2" =~ ^[0-9]+$ ]]; then
  echo "usage: scripts/fuzz.sh TARGET|all SECONDS   (targets: ${targets[*]})" >&2
  exit 2
fi
if [[ "$1" == all ]]; then
  selected=("${targets[@]}")
elif [[ " ${targets[*]} " == *" $1 "* ]]; then
  selected=("$1")
else
  echo "scripts/fuzz.sh: unknown target '$1' (targets: ${targets[*]})" >&2
  exit 2
fi
seconds=$2
build=${SPVLOC_FUZZ_BUILD:-build-fuzz}
cxx=$(command -v clang++-14 || command -v clang++)
# -O1 -g1: ASan's recommended level, line tables for the reports, 3x faster to compile than -O2 -g.
cmake -S fuzz -B "$build" -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" >/dev/null
cmake --build "$build" -j"$(nproc)" --target "${selected[@]/#/fuzz_}" >/dev/null

# Runs one target; prints one summary line; returns non-zero on a finding.
run_one() {
  local t=$1 bin="$build/bin/fuzz_$1" log="$build/logs/$1.log"
  mkdir -p "$build/corpus/$t" "$build/artifacts/$t" "$build/logs"
  local dict=()
  case $t in
    s3d | zind) dict=(-dict=fuzz/json.dict) ;;
    safetensors | reference_cache) dict=(-dict=fuzz/safetensors.dict) ;;
  esac
  local common=(-timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024 "${dict[@]}"
    -artifact_prefix="$build/artifacts/$t/")
  if compgen -G "tests/fixtures/regressions/$t/*" >/dev/null; then
    if ! "$bin" "${common[@]}" tests/fixtures/regressions/"$t"/* >"$log" 2>&1; then
      echo "fuzz $t: a regression input fails again (see $log)"
      return 1
    fi
  fi
  local budget=(-max_total_time="$seconds")
  # A fixed seed and input count make the run reproducible: what passed here passes in CI.
  if [[ -n "${SPVLOC_FUZZ_RUNS:-}" ]]; then
    budget=(-runs="$SPVLOC_FUZZ_RUNS" -seed="${SPVLOC_FUZZ_SEED:-1}" -max_total_time=$((seconds * 10)))
  fi
  if ! "$bin" "${common[@]}" "${budget[@]}" -print_final_stats=1 \
    "$build/corpus/$t" "fuzz/corpus/$t" >"$log" 2>&1; then
    echo "fuzz $t: FAILED, input saved in $build/artifacts/$t/ (see $log):"
    grep -m3 -E "ERROR|runtime error|what\(\)" "$log" | sed 's/^/  /'
    return 1
  fi
  local execs rate corpus
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log")
  corpus=$(find "$build/corpus/$t" "fuzz/corpus/$t" -type f | wc -l)
  echo "fuzz $t: ${execs} inputs (${rate}/s), corpus ${corpus} files, no findings"
}
export -f run_one
export build seconds
printf '%s\n' "${selected[@]}" | xargs -P "${SPVLOC_FUZZ_JOBS:-$(nproc)}" -I{} bash -c 'run_one {}'
