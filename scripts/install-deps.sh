#!/usr/bin/env bash
# Installs the Debian packages spvloc needs (idempotent, quiet). Runs as root or with sudo.
#   scripts/install-deps.sh          everything: library, CLI, tests, fuzzing, Python training and
#                                    batch localization on Dask
#   scripts/install-deps.sh --cli    only what the library and the CLI need (scripts/demo.sh)
set -euo pipefail
# The library and the CLI: compiler, CMake, and the header-only or compiled Debian libraries.
packages=(cmake g++ make pkg-config libeigen3-dev libxtensor-dev libstb-dev nlohmann-json3-dev
  libgeos-dev libexif-dev)
case "${1:-}" in
--cli) ;;
"")
  # Tests, benchmarks, formatting, fuzzing (clang), the training package (PyTorch) and batch
  # localization (Dask's distributed scheduler).
  packages+=(git clang-format doctest-dev libbenchmark-dev pybind11-dev python3-dev
    python3-numpy python3-torch python3-torchvision python3-pytest python3-yaml clang
    libclang-rt-14-dev python3-distributed)
  ;;
*)
  echo "usage: scripts/install-deps.sh [--cli]" >&2
  exit 2
  ;;
esac
if [[ "${SPVLOC_WITH_EMBREE:-0}" == 1 ]]; then packages+=(libembree-dev); fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  sudo=""; [[ $(id -u) -ne 0 ]] && sudo="sudo"
  echo "installing: ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
