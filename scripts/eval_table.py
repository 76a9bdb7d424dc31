#!/usr/bin/python3
"""Prints `spvloc eval --json` reports as one Markdown table, a row per file (named after it):
references per scene, 6-D recalls at 10 cm / 50 cm / 1 m, top-3 at 1 m, the room split of the
failures and queries/s, in percent. With --by-size, a row per home size instead (rooms holding
a reference: 1-3, 4-6, 7-9, 10+), with each report's top-1 and top-3 recall at 1 m over the
queries of those homes.
    scripts/eval_table.py OUT/eval_refine0.json OUT/grid_*.json
    scripts/eval_table.py --by-size OUT/eval_refine0.json OTHER/eval_refine0.json"""
import json
import os
import sys

SIZE_BINS = ((1, 3), (4, 6), (7, 9), (10, None))


def load(path: str, *keys: str) -> dict:
    try:
        with open(path) as f:
            r = json.load(f)
        for k in keys:
            r[k]
        return r
    except (OSError, ValueError, KeyError, TypeError) as e:
        sys.exit(f"error: {path}: not a spvloc eval report ({e})")


def name(path: str) -> str:
    return os.path.splitext(os.path.basename(path))[0]


def row(path: str) -> str:
    r = load(path)
    try:
        t, rooms = r["6d"], r["rooms"]
        cells = [r["references_per_scene"], 100 * t["recall_10cm"], 100 * t["recall_50cm"],
                 100 * t["recall_1m"], 100 * t["top3_recall_1m"], 100 * rooms["room_recall"],
                 100 * rooms["other_room"], 100 * rooms["same_room"], r["queries_per_s"]]
    except (KeyError, TypeError) as e:
        sys.exit(f"error: {path}: not a spvloc eval report ({e})")
    return f"| {name(path)} | " + " | ".join(f"{v:.1f}" for v in cells) + " |"


def size_rows(paths: list) -> list:
    """The --by-size table: homes, queries and references per home of each bin (from the first
    report), then each report's query-weighted top-1 / top-3 recall at 1 m."""
    reports = [load(p, "scenes") for p in paths]
    head = "| rooms | homes | queries | refs/home | " + " | ".join(
        f"{name(p)} R@1m | {name(p)} top-3" for p in paths) + " |"
    lines = [head, "|" + "---|" * (4 + 2 * len(paths))]
    for lo, hi in SIZE_BINS:
        label = f"{lo}-{hi}" if hi else f"{lo}+"
        cells, first = [], None
        for path, r in zip(paths, reports):
            try:
                sel = [s for s in r["scenes"]
                       if s["rooms"] >= lo and (hi is None or s["rooms"] <= hi)]
                q = sum(s["queries"] for s in sel)
                top1 = sum(s["recall_1m"] * s["queries"] for s in sel)
                top3 = sum(s["top3_recall_1m"] * s["queries"] for s in sel)
                refs = sum(s["references"] for s in sel)
            except (KeyError, TypeError) as e:
                sys.exit(f"error: {path}: a scene entry lacks {e}")
            if first is None:
                first = (len(sel), q, refs / len(sel) if sel else 0.0)
            cells += [f"{100 * top1 / q:.1f}", f"{100 * top3 / q:.1f}"] if q else ["-", "-"]
        lines.append(f"| {label} | {first[0]} | {first[1]} | {first[2]:.1f} | " +
                     " | ".join(cells) + " |")
    return lines


def main() -> None:
    args = sys.argv[1:]
    by_size = "--by-size" in args
    paths = [a for a in args if a != "--by-size"]
    if not paths:
        sys.exit(__doc__)
    if by_size:
        print("\n".join(size_rows(paths)))
        return
    print("| setting | refs/scene | R@10cm | R@50cm | R@1m | top-3 R@1m | right room | "
          "fail, other room | fail, right room | queries/s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for path in paths:
        print(row(path))


if __name__ == "__main__":
    main()
