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


def test_by_size_weights_each_home_by_its_queries(tmp_path):
    def scene(rooms, queries, refs, r1, r3):
        return {"scene": f"home_{rooms}", "queries": queries, "references": refs, "rooms": rooms,
                "recall_1m": r1, "top3_recall_1m": r3}

    a = dict(report(0.5), scenes=[scene(2, 10, 20, 0.5, 0.8), scene(3, 30, 40, 0.9, 1.0),
                                  scene(12, 20, 120, 0.25, 0.5)])
    b = dict(report(0.5), scenes=[scene(2, 10, 20, 1.0, 1.0), scene(3, 30, 40, 0.0, 0.5),
                                  scene(12, 20, 120, 0.5, 0.5)])
    (tmp_path / "a.json").write_text(json.dumps(a))
    (tmp_path / "b.json").write_text(json.dumps(b))
    out = run("--by-size", tmp_path / "a.json", tmp_path / "b.json")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "| rooms | homes | queries | refs/home | a R@1m | a top-3 | b R@1m | b top-3 |"
    # 1-3 rooms: (10 x 0.5 + 30 x 0.9) / 40 = 80 %, top-3 (8 + 30) / 40 = 95 %.
    assert lines[2] == "| 1-3 | 2 | 40 | 30.0 | 80.0 | 95.0 | 25.0 | 62.5 |"
    assert lines[3] == "| 4-6 | 0 | 0 | 0.0 | - | - | - | - |"
    assert lines[5] == "| 10+ | 1 | 20 | 120.0 | 25.0 | 50.0 | 50.0 | 50.0 |"
    (tmp_path / "old.json").write_text(json.dumps(report(0.5)))  # no "scenes"
    out = run("--by-size", tmp_path / "old.json")
    assert out.returncode != 0 and "old.json: not a spvloc eval report" in out.stderr
