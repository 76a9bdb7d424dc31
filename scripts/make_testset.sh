#!/usr/bin/env bash
# Generates HOMES homes with seeds SEED_BASE… into DIR/home_SEED and cuts the README's test set
# from them into DIR/testset_90_10_10 (FoV 90°, pitch/roll ±10°, 2 crops per panorama, furnished
# and empty), unless they are there already. The held-out (20000000), selection (30000000) and
# validation (40000000, the trainer's data.val_testset) sets are all made this way.
#   scripts/make_testset.sh SEED_BASE DIR [HOMES=24]
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ $# -lt 2 ]]; then
  echo "usage: scripts/make_testset.sh SEED_BASE DIR [HOMES]" >&2
  exit 2
fi
base=$1 data=$2 homes=${3:-24}
spvloc=build/bin/spvloc
set_dir="$data/testset_90_10_10"
if [[ -f "$set_dir/testset.csv" ]] && ! grep -q "/home_$base\$" "$set_dir/testset.csv"; then
  echo "error: $set_dir was cut from other homes than seeds $base…; use another folder" >&2
  exit 2
fi
mkdir -p "$data"
scenes=()
for ((i = 0; i < homes; ++i)); do
  s=$((base + i))
  if [[ ! -f "$data/home_$s/annotation_3d.json" ]]; then
    rm -rf "$data/home_$s" # an interrupted earlier run's part of it
    "$spvloc" synth --seed "$s" --furnished --out "$data/home_$s" >/dev/null
  fi
  scenes+=("$data/home_$s")
done
[[ -f "$set_dir/testset.csv" ]] ||
  "$spvloc" testset "${scenes[@]}" --out "$set_dir" --fov 90 --pitch-range 10 --roll-range 10 \
    --per-pano 2 --furniture both --seed 1
