"""scripts/eval_table.py: a row per `spvloc eval --json` report, and a clear error otherwise."""
import json
import os
import subprocess
import sys

SCRIPT = os.path.join(os.path.dirname(__file__), "..", "..", "scripts", "eval_table.py")


def report(recall_1m: float) -> dict:
    table = {"recall_10cm": 0.01, "recall_25cm": 0.1, "recall_50cm": 0.4, "recall_1m": recall_1m,
             "recall_1m_30deg": 0.5, "top3_recall_1m": 0.75, "median_terr_cm": 33.0,
             "median_rerr_deg": 8.0}
    return {"n": 10, "6d": table, "2d": table,
            "rooms": {"room_recall": 0.6, "other_room": 0.3, "other_room_top3": 0.1,
                      "same_room": 0.15, "same_room_top3": 0.05},
            "chance_recall_1m": 0.05, "references_per_scene": 52.25, "queries_per_s": 6.5,
            "prepare_s_per_scene": 0.5}


def run(*paths):
    return subprocess.run([sys.executable, SCRIPT, *map(str, paths)], capture_output=True,
                          text=True)


def test_one_row_per_report(tmp_path):
    for name, r in (("grid_global_0.7_refine0", 0.555), ("eval_refine1", 0.5)):
        (tmp_path / f"{name}.json").write_text(json.dumps(report(r)))
    out = run(tmp_path / "grid_global_0.7_refine0.json", tmp_path / "eval_refine1.json")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith("| setting | refs/scene |") and len(lines) == 4
    assert lines[2] == ("| grid_global_0.7_refine0 | 52.2 | 1.0 | 40.0 | 55.5 | 75.0 | 60.0 | "
                        "30.0 | 15.0 | 6.5 |")
    assert lines[3].startswith("| eval_refine1 | 52.2 | 1.0 | 40.0 | 50.0 |")


def test_bad_report_names_the_file(tmp_path):
    old = report(0.5)
    del old["rooms"]  # a report of an older spvloc
    (tmp_path / "old.json").write_text(json.dumps(old))
    (tmp_path / "broken.json").write_text("{not json")
    for name in ("old.json", "broken.json", "missing.json"):
        out = run(tmp_path / name)
        assert out.returncode != 0
        assert f"{name}: not a spvloc eval report" in out.stderr
    assert run().returncode != 0
