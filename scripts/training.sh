#!/usr/bin/env bash
# The long mini training run across sessions (models/README.md, docs/training.md). A session's
# background jobs end with it, so the run's resumable checkpoint (weights, Adam, schedule,
# step, config; one file, replaced) and its log are committed under models/ and resumed from.
#   scripts/training.sh resume [TRAINER ARGS...]   start or continue it in the background
#   scripts/training.sh save                       copy its checkpoint (Adam's moments in bf16:
#                                                  compact_checkpoint) and log into models/
# resume: puts the committed checkpoint and log into RUN (default runs/mini6) unless RUN has a
# newer one, makes the validation set (scripts/make_testset.sh 40000000 validation) if it is
# missing, copies the built spvloc_py and the spvloc_train sources into RUN/lib (a rebuild or an
# edit cannot pull them from under the trainer: its lazy imports of edited modules once crashed
# a run) and starts the trainer with --resume at nice NICE (default 10), logging to
# RUN/train.out. Extra arguments go to the trainer (e.g. --steps 12000 --milestone-steps 9000
# 10500).
set -euo pipefail
cd "$(dirname "$0")/.."
run=${RUN:-runs/mini6}
checkpoint=models/spvloc-mini.resume.pt log=models/spvloc-mini.resume.log
case "${1:-}" in
resume)
  shift
  mkdir -p "$run/lib"
  if [[ ! -f "$run/last.pt" || "$checkpoint" -nt "$run/last.pt" ]]; then
    cp "$checkpoint" "$run/last.pt"
    cp "$log" "$run/train.log"
    rm -f "$run/config.yaml" # the checkpoint carries the run's config
  fi
  [[ -f validation/testset_90_10_10/testset.csv ]] || scripts/make_testset.sh 40000000 validation
  module=$(ls -t build*/python/spvloc_py*.so 2>/dev/null | head -n 1)
  [[ -n "$module" ]] || { echo "error: spvloc_py is not built (scripts/build.sh)" >&2; exit 1; }
  cp "$module" "$run/lib/"
  rm -rf "$run/lib/spvloc_train"
  cp -r python/spvloc_train "$run/lib/"
  PYTHONPATH=$run/lib nohup nice -n "${NICE:-10}" /usr/bin/python3 -m spvloc_train.train \
    --config python/configs/mini.yaml --out "$run" --resume "$@" >>"$run/train.out" 2>&1 &
  echo "training in the background (pid $!): tail -f $run/train.log"
  ;;
save)
  [[ -f "$run/last.pt" ]] || { echo "error: $run/last.pt does not exist" >&2; exit 1; }
  step=$(PYTHONPATH=python /usr/bin/python3 -c "import sys; from spvloc_train.train import \
compact_checkpoint; print(compact_checkpoint(sys.argv[1], sys.argv[2]))" "$run/last.pt" "$checkpoint.new")
  size=$(stat -c %s "$checkpoint.new")
  if ((size > 15 * 1024 * 1024)); then
    rm -f "$checkpoint.new"
    echo "error: $run/last.pt is $size bytes compacted (> 15 MiB)" >&2
    exit 1
  fi
  mv "$checkpoint.new" "$checkpoint"
  cp "$run/train.log" "$log"
  echo "saved step $step to $checkpoint ($size bytes, Adam moments in bf16) and $log"
  ;;
*)
  echo "usage: scripts/training.sh resume [TRAINER ARGS...] | save" >&2
  exit 2
  ;;
esac
