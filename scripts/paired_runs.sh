#!/usr/bin/env bash
# One training lever judged as the model issue asks (models/README.md): two short runs side by
# side from one resumable checkpoint, with the same seed, data and schedule, 1 torch thread each
# at nice NICE (default 10). The second run also gets the lever's trainer arguments. Both are
# then exported and scored with `spvloc eval` on the selection set (paper protocol and the
# default pipeline), plus the real Structured3D apartment where present
# (scripts/s3d_localize.sh). The summary goes to OUT/summary.txt.
#   scripts/paired_runs.sh CHECKPOINT OUT STEPS LR DECAY_STEP -- LEVER ARGS...
#   e.g. scripts/paired_runs.sh models/spvloc-mini.resume.pt runs/plain 23500 6.25e-5 23000 \
#          -- --set data.plain_finish_prob=0.3
# STEPS and DECAY_STEP are absolute step numbers (the checkpoint's step + the run's length).
# LEVER_CHECKPOINT=FILE starts the lever arm from FILE instead, e.g. a checkpoint grown into a
# larger configuration by spvloc_train.grow (the capacity lever; LEVER ARGS may then be empty).
# The lr is multiplied by train.gamma at DECAY_STEP. The runs are in OUT/{control,lever}.
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ $# -lt 6 || "$6" != -- ]]; then
  echo "usage: scripts/paired_runs.sh CHECKPOINT OUT STEPS LR DECAY_STEP -- LEVER ARGS..." >&2
  exit 2
fi
checkpoint=$1 out=$2 steps=$3 lr=$4 decay=$5
shift 6
lever=("$@")
module=$(ls -t build*/python/spvloc_py*.so 2>/dev/null | head -n 1)
[[ -n "$module" ]] || { echo "error: spvloc_py is not built (scripts/build.sh)" >&2; exit 1; }
[[ -f selection/testset_90_10_10/testset.csv ]] || scripts/make_testset.sh 30000000 selection
[[ -f validation/testset_90_10_10/testset.csv ]] || scripts/make_testset.sh 40000000 validation
# Each arm trains from its own copy of the module and the trainer sources (training.sh's reason).
declare -A start=([control]=$checkpoint [lever]=${LEVER_CHECKPOINT:-$checkpoint})
for arm in control lever; do
  mkdir -p "$out/$arm/lib"
  [[ -f "$out/$arm/last.pt" ]] || cp "${start[$arm]}" "$out/$arm/last.pt"
  cp "$module" "$out/$arm/lib/"
  rm -rf "$out/$arm/lib/spvloc_train"
  cp -r python/spvloc_train "$out/$arm/lib/"
done
train() { # ARM EXTRA...
  local arm=$1
  shift
  PYTHONPATH=$out/$arm/lib nice -n "${NICE:-10}" /usr/bin/python3 -m spvloc_train.train \
    --config python/configs/mini.yaml --out "$out/$arm" --resume --threads 1 --steps "$steps" \
    --milestone-steps "$decay" --lr "$lr" "$@" >>"$out/$arm/train.out" 2>&1
}
train control &
control=$!
train lever "${lever[@]}" &
wait "$control" $!
{
  echo "paired runs from $checkpoint to step $steps (lr $lr, decay at $decay); lever: ${LEVER_CHECKPOINT:+start from $LEVER_CHECKPOINT }${lever[*]}"
  for arm in control lever; do
    PYTHONPATH=python /usr/bin/python3 -m spvloc_train.export "$out/$arm/last.pt" \
      "$out/$arm/final.safetensors" >/dev/null
    echo "== $arm: $(grep 'validation at step' "$out/$arm/train.log" | tail -n 1 | cut -c1-110)"
    for protocol in paper recommended; do
      printf '%s selection, %s: ' "$arm" "$protocol"
      build/bin/spvloc eval --testset selection/testset_90_10_10 --model "$out/$arm/final.safetensors" \
        --protocol "$protocol" --json "$out/$arm/selection_$protocol.json" | grep -E '^(6D|2D)' | tr '\n' ' '; echo
    done
    scripts/s3d_localize.sh "$out/$arm/final.safetensors" "$out/$arm/s3d"
  done
} | tee "$out/summary.txt"
