#!/usr/bin/env bash
# Builds the doctest suites of the modules with raw-memory code (buffers, BVH, kernels) with
# AddressSanitizer + UndefinedBehaviorSanitizer (SPVLOC_SANITIZE=ON, -O1 -g1: ASan's recommended
# level, and 3x faster to compile than -O2 -g) into build-sanitize/ and runs them: core, tensor,
# geometry, scene, io, render, and nn's ops and mini-configuration cases (its paper and
# ResNet-18 parity runs take minutes under ASan). localize and the CLI are left to the Release
# suite and the parsers to the fuzzers (scripts/fuzz.sh, also ASan + UBSan): their TUs are the
# heaviest to compile and kept CI over its 30-minute budget. Extra args go to ctest.
# Environment: SPVLOC_SANITIZE_BUILD (build dir), SPVLOC_SANITIZE_MODULES (module list).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${SPVLOC_SANITIZE_BUILD:-build-sanitize}
read -r -a modules <<<"${SPVLOC_SANITIZE_MODULES:-core tensor geometry scene io render nn}"
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
  -DSPVLOC_SANITIZE=ON \
  -DSPVLOC_BUILD_EXAMPLES=OFF -DSPVLOC_BUILD_PYTHON=OFF >/dev/null
available=$(cmake --build "$build" --target help | sed -n 's/^\.\.\. \(spvloc_tests_[a-z_]*\).*/\1/p')
targets=() tests=()
for m in "${modules[@]}"; do
  if grep -qx "spvloc_tests_$m" <<<"$available"; then
    targets+=("spvloc_tests_$m")
    tests+=("$m")
  fi
done
cmake --build "$build" -j"$(nproc)" --target "${targets[@]}"
# A sanitizer report aborts the test (a signal, never a quiet exit status).
export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1:strict_string_checks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:abort_on_error=1:print_stacktrace=1}
nn=0
if [[ " ${tests[*]} " == *" nn "* ]]; then
  nn=1
  tests=("${tests[@]/nn/nn_parity_data_mini}")
fi
regex="^($(IFS='|'; echo "${tests[*]}"))\$"
cd "$build"
ctest --output-on-failure -j"$(nproc)" -R "$regex" "$@"
if ((nn)); then # nn without the paper, ResNet-18, mini-deep, mini-wide and mini-q256 parity cases (minutes under ASan)
  echo "nn (sanitized, mini configuration and ops):"
  SPVLOC_PARITY_DIR="$PWD/parity" bin/spvloc_tests_nn -tce='*paper network*,*resnet18 network*,*mini-deep network*,*mini-wide network*,*mini-q256 network*'
fi
