#!/usr/bin/python3
"""Prints `spvloc eval --json` reports as one Markdown table, a row per file (named after it):
references per scene, 6-D recalls at 10 cm / 50 cm / 1 m, top-3 at 1 m, the room split of the
failures and queries/s, in percent.
    scripts/eval_table.py OUT/eval_refine0.json OUT/grid_*.json"""
import json
import os
import sys


def row(path: str) -> str:
    try:
        with open(path) as f:
            r = json.load(f)
        t, rooms = r["6d"], r["rooms"]
        cells = [r["references_per_scene"], 100 * t["recall_10cm"], 100 * t["recall_50cm"],
                 100 * t["recall_1m"], 100 * t["top3_recall_1m"], 100 * rooms["room_recall"],
                 100 * rooms["other_room"], 100 * rooms["same_room"], r["queries_per_s"]]
    except (OSError, ValueError, KeyError, TypeError) as e:
        sys.exit(f"error: {path}: not a spvloc eval report ({e})")
    name = os.path.splitext(os.path.basename(path))[0]
    return f"| {name} | " + " | ".join(f"{v:.1f}" for v in cells) + " |"


def main() -> None:
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    print("| setting | refs/scene | R@10cm | R@50cm | R@1m | top-3 R@1m | right room | "
          "fail, other room | fail, right room | queries/s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for path in sys.argv[1:]:
        print(row(path))


if __name__ == "__main__":
    main()
