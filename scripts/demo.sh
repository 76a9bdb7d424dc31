#!/usr/bin/env bash
# End-to-end demo: install what the CLI needs, build only the CLI, generate a home, render a
# photo-like query at a pose the localizer is not told, localize it with the shipped mini model,
# print the estimate, its error against the hidden truth and the timing, and write the result
# picture. About 3 minutes on 2 cores from a fresh clone with the packages present (README).
#
#   scripts/demo.sh [OUT_DIR]        (SPVLOC_BUILD_DIR=dir to use an existing build folder)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-demo-output}
build=${SPVLOC_BUILD_DIR:-build}
seed=${SPVLOC_DEMO_SEED:-12}
yaw_deg=35
fov_deg=90
model=models/spvloc-mini.safetensors
start=$SECONDS

echo "== 1/5 Debian packages the CLI needs (compiler, CMake, Eigen, xtensor, GEOS, stb, libexif)"
scripts/install-deps.sh --cli
echo "== 2/5 build the spvloc command-line tool only into $build/ ($(nproc) cores; about 2 min on 2)"
if [[ "$build" == build ]]; then
  scripts/build.sh --cli >/dev/null
else
  cmake --build "$build" -j"$(nproc)" --target spvloc_cli >/dev/null
fi
spvloc="$build/bin/spvloc"
echo "   built $spvloc in $((SECONDS - start)) s"

mkdir -p "$out"
echo "== 3/5 generate a home (seed $seed) -> $out/home: floor plan, doors, windows, furniture,"
echo "   and photo-like panoramas; the localizer will only see its semantic 3-D model"
rm -rf "$out/home"
"$spvloc" synth --seed "$seed" --out "$out/home"

# The hidden truth: the first panorama position of the home (camera_xyz.txt, millimetres),
# looking at yaw $yaw_deg degrees. Only the photo and its FoV are given to the localizer.
xyz_file=$(find "$out/home/2D_rendering" -name camera_xyz.txt | sort | head -n 1)
read -r x_mm y_mm z_mm <"$xyz_file"
at=$(awk -v x="$x_mm" -v y="$y_mm" -v z="$z_mm" 'BEGIN { printf "%.4f,%.4f,%.4f", x/1000, y/1000, z/1000 }')
echo "== 4/5 render the query photo -> $out/query.png (${fov_deg} deg FoV, yaw $yaw_deg deg)"
"$spvloc" render "$out/home" --at "$at" --kind rgb --yaw "$yaw_deg" --pitch 0 --roll 0 \
  --fov "$fov_deg" --size 240x320 --out "$out/query.png"

echo "== 5/5 localize: render reference panoramas on a 1.2 m grid, match the photo against each,"
echo "   keep the 3 best places, regress the pose, verify each by rendering the model there"
if [[ ! -f "$model" ]]; then
  cat <<MSG
$model does not exist yet: the trained mini model has not been shipped, so this demo stops
here. What it did: built spvloc, generated the home $out/home and rendered the query photo
$out/query.png (${fov_deg} deg FoV). No pose was estimated.
MSG
  exit 3
fi
# The default pipeline: the top 3 places, each verified by rendering the model at its pose;
# the confidence is the model's calibrated probability of being within 1 m.
"$spvloc" localize --scene "$out/home" --model "$model" --image "$out/query.png" \
  --fov "$fov_deg" --gt "$at,$yaw_deg" --viz "$out/result.png"
echo "hidden truth: position ($at) m, yaw $yaw_deg deg; picture: $out/result.png"
echo "demo done in $((SECONDS - start)) s"
