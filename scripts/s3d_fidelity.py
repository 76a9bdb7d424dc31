#!/usr/bin/python3
"""Rendering fidelity on a real Structured3D scene (docs/scenes.md): our semantic panorama at each
capture point against the dataset's own `empty/semantic.png` (NYU40 colours).

    scripts/s3d_fidelity.py [SCENE] [--spvloc build/bin/spvloc] [--extent home|room] [--min 0.97]

Agreement counts the pixels the dataset labels with a structural class (wall, floor, ceiling,
door, window); its other pixels (unlabelled black where a window or opening shows no geometry,
the few non-structural labels) are reported and left out. Prints one line per panorama, the
total and the confusion of the disagreeing pixels; exits 1 below --min. Skips (exit 0) when
SCENE is absent: the scene is not redistributable and is never part of the project.
"""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np
from PIL import Image

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLASSES = ["void", "floor", "ceiling", "wall", "door", "window"]
# NYU40 colours of the structural classes in Structured3D's semantic panoramas.
NYU40 = {(152, 223, 138): 1, (78, 71, 183): 2, (174, 199, 232): 3, (214, 39, 40): 4,
         (197, 176, 213): 5}
# Our palette (include/spvloc/render/colorize.hpp, semantic_palette).
OURS = {(0, 0, 0): 0, (214, 150, 62): 1, (240, 235, 140): 2, (170, 170, 170): 3,
        (40, 110, 220): 4, (60, 200, 90): 5}


def classes(path: str, palette: dict) -> np.ndarray:
    """Class ids of a colour image; -1 where the colour is not in `palette`."""
    rgb = np.asarray(Image.open(path).convert("RGB")).astype(np.int32)
    key = (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]
    out = np.full(key.shape, -1, np.int64)
    for (r, g, b), c in palette.items():
        out[key == ((r << 16) | (g << 8) | b)] = c
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene", nargs="?",
                    default=os.path.join(ROOT, "..", "shared", "data", "structured3d", "scene_03262"))
    ap.add_argument("--spvloc", default=os.path.join(ROOT, "build", "bin", "spvloc"))
    ap.add_argument("--extent", choices=["home", "room"], default="room")
    ap.add_argument("--min", type=float, default=0.97, help="least total agreement (fraction)")
    args = ap.parse_args()
    renders = os.path.join(args.scene, "2D_rendering")
    if not os.path.isdir(renders):
        print(f"skipped: {args.scene} is absent (the Structured3D scene is never committed)")
        return 0
    agree = total = left_out = 0
    confusion = np.zeros((len(CLASSES), len(CLASSES)), np.int64)  # [dataset, ours]
    with tempfile.TemporaryDirectory() as tmp:
        for pano in sorted(os.listdir(renders)):
            folder = os.path.join(renders, pano, "panorama")
            reference = os.path.join(folder, "empty", "semantic.png")
            if not os.path.isfile(reference):
                continue
            with open(os.path.join(folder, "camera_xyz.txt")) as f:
                xyz_m = [float(v) / 1000.0 for v in f.read().split()]
            theirs = classes(reference, NYU40)
            out = os.path.join(tmp, f"{pano}.png")
            subprocess.run([args.spvloc, "render", args.scene,
                            "--at", ",".join(f"{v:.6f}" for v in xyz_m), "--kind", "semantic",
                            "--size", f"{theirs.shape[0]}x{theirs.shape[1]}", "--extent",
                            args.extent, "--empty", "--out", out],
                           check=True, stdout=subprocess.DEVNULL)
            ours = classes(out, OURS)
            scored = theirs >= 0
            same = int((ours[scored] == theirs[scored]).sum())
            n = int(scored.sum())
            np.add.at(confusion, (theirs[scored], np.maximum(ours[scored], 0)), 1)
            agree, total, left_out = agree + same, total + n, left_out + int((~scored).sum())
            print(f"panorama {pano}: {100.0 * same / n:.2f} % of {n} structural pixels agree "
                  f"({100.0 * (~scored).mean():.2f} % not structural in the dataset, left out)")
    if total == 0:
        print(f"error: {renders}: no panorama/empty/semantic.png found", file=sys.stderr)
        return 1
    share = agree / total
    print(f"total: {100.0 * share:.3f} % of {total} structural pixels agree "
          f"({left_out} pixels left out), extent {args.extent}")
    print("disagreements (dataset -> ours, share of scored pixels):")
    for t in range(len(CLASSES)):
        for o in range(len(CLASSES)):
            if t != o and confusion[t, o]:
                print(f"  {CLASSES[t]:>7} -> {CLASSES[o]:<7} {100.0 * confusion[t, o] / total:.2f} %")
    if share < args.min:
        print(f"below --min {args.min:.2f}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
