#!/usr/bin/env bash
# Builds the test suite and the CLI with AddressSanitizer + UndefinedBehaviorSanitizer
# (SPVLOC_SANITIZE=ON, RelWithDebInfo) into build-sanitize/ and runs ctest there on the modules
# where memory errors matter most: every module's doctest executable except nn, whose paper and
# ResNet-18 parity runs are too slow under ASan (nn runs its mini-config cases only), plus the
# CLI bad-input table. Extra args go to ctest. Environment: SPVLOC_SANITIZE_BUILD (build dir).
# (Other tests a module adds, e.g. scene_cli_*, are covered by the table and not rerun here.)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${SPVLOC_SANITIZE_BUILD:-build-sanitize}
modules=(core tensor geometry scene io render localize cli nn)
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSPVLOC_SANITIZE=ON \
  -DSPVLOC_BUILD_EXAMPLES=OFF -DSPVLOC_BUILD_PYTHON=OFF >/dev/null
available=$(cmake --build "$build" --target help | sed -n 's/^\.\.\. \(spvloc_tests_[a-z_]*\).*/\1/p')
targets=(spvloc_cli) tests=()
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
if ((nn)); then # nn without the paper and ResNet-18 parity cases (minutes under ASan)
  echo "nn (sanitized, mini configuration and ops):"
  SPVLOC_PARITY_DIR="$PWD/parity" bin/spvloc_tests_nn -tce='*paper network*,*resnet18 network*'
fi
