#!/usr/bin/env bash
# Localization on the real Structured3D apartment (models/README.md, "Real scene"): queries
# cropped from the dataset's own photoreal panoramas, and from our renders of the same scene at
# the same poses (same crops, our RGB renderer), scored with `spvloc eval`: the default
# (recommended) pipeline into OUT/eval_KIND.json, the paper's protocol into
# OUT/eval_KIND_paper.json.
# The gap between the two is the appearance gap; the second against the held-out set is the
# layout gap. Measuring only: the scene is never trained on nor committed; skips when absent.
# FILL=L renders ours with `spvloc render --fill-light L` (evener light, docs/rendering.md): how
# much the model reads the lighting rather than the layout. LIGHT=N renders them with
# `--light-samples N` (smooth light, no render grain), SUN=S with `--sun S` (sunlight patches
# through a window of each room), WINDOW=W with `--window-light W` (daylight from the windows),
# GLASS=G with `--glass-doors G` (that share of the doors in glass).
#   [PER_PANO=20] [FILL=0] [LIGHT=1] [SUN=0] [WINDOW=0] [GLASS=0] scripts/s3d_localize.sh MODEL [OUT=s3d_eval] [SCENE=../shared/data/structured3d/scene_03262]
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ $# -lt 1 ]]; then
  echo "usage: scripts/s3d_localize.sh MODEL [OUT] [SCENE]" >&2
  exit 2
fi
model=$1 out=${2:-s3d_eval} scene=${3:-../shared/data/structured3d/scene_03262}
spvloc=build/bin/spvloc
if [[ ! -f "$scene/annotation_3d.json" ]]; then
  echo "skipped: $scene is absent (the Structured3D scene is never committed)"
  exit 0
fi
name=$(basename "$scene")
ours="$out/ours/$name"
# Our renders: the scene's annotation and capture points, RGB panoramas from our renderer
# (no furniture in the annotation, so full = empty).
mkdir -p "$ours"
cp "$scene/annotation_3d.json" "$ours/"
for cam in "$scene"/2D_rendering/*/panorama/camera_xyz.txt; do
  pano=$(basename "$(dirname "$(dirname "$cam")")")
  dir="$ours/2D_rendering/$pano/panorama"
  [[ -f "$dir/empty/rgb_rawlight.png" ]] && continue
  mkdir -p "$dir/full" "$dir/empty"
  cp "$cam" "$dir/"
  at=$(awk '{printf "%.6f,%.6f,%.6f", $1 / 1000, $2 / 1000, $3 / 1000}' "$cam")
  "$spvloc" render "$ours" --at "$at" --kind rgb --size 512x1024 \
    --fill-light "${FILL:-0}" --light-samples "${LIGHT:-1}" \
    --sun "${SUN:-0}" --window-light "${WINDOW:-0}" --glass-doors "${GLASS:-0}" --out "$dir/full/rgb_rawlight.png" >/dev/null
  cp "$dir/full/rgb_rawlight.png" "$dir/empty/rgb_rawlight.png"
done
# The same crops (same seed and panoramas) from each; FoV 90, pitch/roll ±10 as the README's
# protocol, PER_PANO poses per panorama (default 20: 360 queries, a standard error of about
# 2.5 points; 5 gave 90 and ±5), furnished and empty.
for kind in photoreal ours; do
  src=$scene
  [[ $kind == ours ]] && src=$ours
  set_dir="$out/testset_$kind"
  [[ -f "$set_dir/testset.csv" ]] ||
    "$spvloc" testset "$src" --out "$set_dir" --fov 90 --pitch-range 10 --roll-range 10 \
      --per-pano "${PER_PANO:-20}" --furniture both --seed 1 >/dev/null
  echo "== $kind, recommended pipeline"
  "$spvloc" eval --testset "$set_dir" --model "$model" --json "$out/eval_$kind.json" |
    grep -E '^(6D|rooms:|chance|confidence)'
  echo "== $kind, paper protocol"
  "$spvloc" eval --testset "$set_dir" --model "$model" --protocol paper \
    --json "$out/eval_${kind}_paper.json" | grep -E '^(6D|rooms:)'
done
