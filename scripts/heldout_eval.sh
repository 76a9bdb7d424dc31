#!/usr/bin/env bash
# Held-out evaluation of a model (models/README.md): generates the test homes (seeds 20000000…,
# disjoint from training and validation), cuts the FoV 90° / pitch-roll ±10° test set and runs
# `spvloc eval` with the default (recommended) pipeline (OUT/eval_recommended.json, with the
# confidence's reliability diagram OUT/reliability.png when the model has a confidence model),
# then under the paper's protocol without and with one refinement iteration
# (OUT/eval_refine{0,1}.json), with the top 3 refined and re-ranked (OUT/eval_rerank3.json) and
# with the top 3 spaced 1 m apart (OUT/eval_spaced.json). GRID_STUDY=1 adds the paper's Table 3:
# global grids of 0.7–2.0 m and per-room grids, each without and with one refinement
# (OUT/grid_SCHEME_STEP_refineK.json). `scripts/eval_table.py OUT/*.json` tabulates them.
#   [HELDOUT_DATA=DIR] [SEED_BASE=20000000] [GRID_STUDY=1] scripts/heldout_eval.sh MODEL OUT
#       [HOMES=24] [THREADS=2]
# SEED_BASE=30000000 gives the selection set: same protocol, other homes, for choosing between
# checkpoints (and fitting the confidence: `spvloc eval ... --fit-confidence`) without looking at
# the held-out set.
# Homes and the test set are kept in HELDOUT_DATA (default OUT) and reused by later runs, so
# several models can be scored on one generated set.
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ $# -lt 2 ]]; then
  echo "usage: scripts/heldout_eval.sh MODEL OUT [HOMES] [THREADS]" >&2
  exit 2
fi
model=$1 out=$2 homes=${3:-24} threads=${4:-2} base=${SEED_BASE:-20000000}
spvloc=build/bin/spvloc
data=${HELDOUT_DATA:-$out}
set_dir="$data/testset_90_10_10"
mkdir -p "$out"
scripts/make_testset.sh "$base" "$data" "$homes"
# evaluate NAME OPTIONS...: one `spvloc eval` setting into OUT/NAME.json.
evaluate() {
  local name=$1
  shift
  "$spvloc" eval --testset "$set_dir" --model "$model" --threads "$threads" "$@" \
    --json "$out/$name.json"
}
# The reliability diagram needs a confidence model (the header's `confidence` metadata).
if head -c 1000000 "$model" | grep -qa '"confidence"'; then
  evaluate eval_recommended --reliability "$out/reliability.png"
else
  evaluate eval_recommended
fi
evaluate eval_refine0 --protocol paper
evaluate eval_refine1 --protocol paper --refine 1
# The paper's protocol extended: the top 3 refined once each and re-ranked by their refinement
# scores; the top 3 spaced 1 m apart.
evaluate eval_rerank3 --protocol paper --refine 1 --refine-candidates 3
evaluate eval_spaced --protocol paper --candidate-spacing 1
if [[ ${GRID_STUDY:-0} == 1 ]]; then
  # global 1.2 m without re-ranking is eval_refine{0,1} above.
  for grid in "global 0.7" "global 0.9" "rooms 1.2" "global 1.5" "rooms 1.5" "global 2.0" \
    "rooms 2.0"; do
    read -r scheme step <<<"$grid"
    for refine in 0 1; do
      evaluate "grid_${scheme}_${step}_refine$refine" --protocol paper --grid "$scheme" \
        --grid-step "$step" --refine "$refine"
    done
  done
fi
