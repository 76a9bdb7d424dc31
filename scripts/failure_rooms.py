#!/usr/bin/python3
"""Splits a model's top-1 failures (2D error >= 1 m) on a generated test set by room.

For each query of a `scripts/heldout_eval.sh` test set it runs `spvloc localize --top 3` at the
query's FoV and asks the generator (`spvloc_py.Home(seed)`, the homes are named home_SEED) which
room holds the top-1 estimate and the true position: a failure in another room is a retrieval
error between places, one in the right room a pose error within it. "right one in top 3" marks failures that a later
candidate would have fixed.
    PYTHONPATH=build/python /usr/bin/python3 scripts/failure_rooms.py MODEL [TESTSET_DIR] [--OPT ...]
TESTSET_DIR defaults to selection/testset_90_10_10 (the selection set). Options after it go to
`spvloc localize`, e.g. `--refine 1 --refine-candidates 3` to split the re-ranked estimates."""
import collections
import csv
import json
import math
import os
import subprocess
import sys
import tempfile

import spvloc_py


def localize(scene: str, model: str, fov: str, images: list, options: list) -> list:
    """Top-3 candidates per image from the CLI (JSON Lines, one per image, in list order)."""
    with tempfile.NamedTemporaryFile("w", suffix=".txt") as lst:
        lst.write("".join(os.path.abspath(p) + "\n" for p in images))
        lst.flush()
        run = subprocess.run(["build/bin/spvloc", "localize", "--scene", scene, "--model", model,
                              "--list", lst.name, "--fov", fov, "--top", "3", "--json", *options],
                             capture_output=True, text=True)
    if run.returncode != 0:
        sys.exit(f"error: spvloc localize on {scene} failed:\n{run.stderr.strip()}")
    results = [json.loads(line)["candidates"] for line in run.stdout.splitlines()
               if line.startswith("{")]
    if len(results) != len(images):
        sys.exit(f"error: {scene}: {len(results)} results for {len(images)} images")
    return results


def main() -> None:
    if len(sys.argv) < 2 or sys.argv[1].startswith("--"):
        sys.exit(__doc__)
    model, rest = sys.argv[1], sys.argv[2:]
    root = "selection/testset_90_10_10"
    if rest and not rest[0].startswith("--"):
        root, rest = rest[0], rest[1:]
    by_scene = collections.defaultdict(list)
    try:
        rows = list(csv.DictReader(open(os.path.join(root, "testset.csv"))))
    except OSError as e:
        sys.exit(f"error: {e}")
    for row in rows:
        by_scene[os.path.normpath(os.path.join(root, row["scene"])), row["fov"]].append(row)
    counts = collections.Counter()
    for (scene, fov), rows in sorted(by_scene.items()):
        home = spvloc_py.Home(int(os.path.basename(scene).split("_")[-1]))
        images = [os.path.join(root, r["path"], "rgb_rawlight.png") for r in rows]
        for row, cands in zip(rows, localize(scene, model, fov, images, rest)):
            truth = (float(row["x"]) / 1000, float(row["y"]) / 1000)
            errors = [math.dist(c["position_m"][:2], truth) for c in cands]
            if errors[0] < 1:
                counts["within 1 m"] += 1
                continue
            same = home.room_at(*cands[0]["position_m"][:2]) == home.room_at(*truth)
            kind = "right room, > 1 m" if same else "other room"
            counts[kind + (", right one in top 3" if any(e < 1 for e in errors[1:]) else "")] += 1
    total = sum(counts.values())
    for kind, n in sorted(counts.items()):
        print(f"{kind}: {n} ({100 * n / total:.1f} %)")


if __name__ == "__main__":
    main()
