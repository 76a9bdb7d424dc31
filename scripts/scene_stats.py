#!/usr/bin/env python3
"""Statistics of generated homes: runs `spvloc synth` and `spvloc info --json` for seeds
0..N-1 and prints a textual summary (docs/scenes.md quotes it).
Usage: scripts/scene_stats.py [--bin build/bin/spvloc] [--count 100] [--furnished]"""
import argparse, json, math, os, statistics, subprocess, tempfile

ap = argparse.ArgumentParser()
ap.add_argument("--bin", default="build/bin/spvloc")
ap.add_argument("--count", type=int, default=100)
ap.add_argument("--furnished", action="store_true")
args = ap.parse_args()

rows = []
with tempfile.TemporaryDirectory() as tmp:
    for seed in range(args.count):
        out = os.path.join(tmp, str(seed))
        cmd = [args.bin, "synth", "--seed", str(seed), "--out", out] + (["--furnished"] if args.furnished else [])
        subprocess.run(cmd, check=True, capture_output=True)
        info = json.loads(subprocess.run([args.bin, "info", out, "--json"], check=True,
                                         capture_output=True, text=True).stdout)
        with open(os.path.join(out, "annotation_3d.json")) as f:
            ann = json.load(f)
        xy = [j["coordinate"][:2] for j in ann["junctions"]]
        axis = all(abs(n) < 1e-9 or abs(abs(n) - 1) < 1e-9 for p in ann["planes"] for n in p["normal"][:2])
        info["rotated"] = not axis
        info["height_m"] = max(j["coordinate"][2] for j in ann["junctions"]) / 1000
        info["non_rect_rooms"] = sum(r["floor_vertices"] > 4 for r in info["room_list"])
        info["corridor"] = any(r["type"] == "corridor" for r in info["room_list"])
        rows.append(info)


def summary(key, fmt="{:.1f}"):
    v = [r[key] for r in rows]
    return (f"{key}: mean " + fmt.format(statistics.mean(v)) + ", median " + fmt.format(statistics.median(v)) +
            ", min " + fmt.format(min(v)) + ", max " + fmt.format(max(v)))


print(f"{len(rows)} homes (seeds 0..{len(rows) - 1}{', furnished' if args.furnished else ''})")
for key in ["rooms", "floor_area_m2", "doors", "open_passages", "windows", "panoramas", "planes", "triangles", "objects", "height_m"]:
    print("  " + summary(key, "{:.2f}" if key == "height_m" else "{:.1f}"))
hist = [sum(r["rooms"] == k for r in rows) for k in range(1, 11)]
print("  rooms histogram (1..10): " + " ".join(str(h) for h in hist))
print(f"  homes with a corridor: {sum(r['corridor'] for r in rows)}")
print(f"  homes rotated off the axes: {sum(r['rotated'] for r in rows)}")
print(f"  homes with a non-rectangular (L-shaped or other) room: {sum(r['non_rect_rooms'] > 0 for r in rows)}"
      f" ({sum(r['non_rect_rooms'] for r in rows)} rooms in all)")
print(f"  homes with an open passage: {sum(r['open_passages'] > 0 for r in rows)}")
