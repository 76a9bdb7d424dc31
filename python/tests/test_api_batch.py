"""`python3 -m spvloc.batch` on a local Dask cluster of 2 workers: every photo of two buildings
gets the line `spvloc localize --json` prints for it, plus its id; bad lists are refused."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from api_support import MODEL, run_cli as cli, without_timing

pytest.importorskip("distributed")

def batch(*args):
    return subprocess.run([sys.executable, "-m", "spvloc.batch", *map(str, args)],
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})


@pytest.fixture(scope="module")
def testset(tmp_path_factory):
    """Two generated homes and a FoV-90 test set cut from both."""
    root = tmp_path_factory.mktemp("batch")
    for seed in (7, 8):
        cli("synth", "--seed", seed, "--out", root / f"home_{seed}")
    cli("testset", root / "home_7", root / "home_8", "--out", root / "set", "--fov", 90,
        "--seed", 2)
    return root


def test_testset_on_two_workers_equals_cli(testset):
    out = testset / "results.jsonl"
    run = batch("--scheduler", "local", "--workers", 2, "--model", MODEL,
                "--testset", testset / "set", "--out", out)
    assert run.returncode == 0, run.stderr
    assert "on 2 workers (local)" in run.stderr and "top-1 within 1 m:" in run.stderr
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    rows = (testset / "set" / "testset.csv").read_text().splitlines()[1:]
    assert [x["id"] for x in lines] == [r.split(",")[0] for r in rows]  # input order
    assert {Path(x["image"]).parts[-7] for x in lines} == {"home_7", "home_8"}
    for line in lines[:: max(1, len(lines) // 3)]:  # a few photos of both homes, as the CLI
        scene = testset / Path(line["id"]).parts[0]
        expected = json.loads(cli("localize", "--scene", scene, "--model", MODEL, "--image",
                                  line["image"], "--fov", 90, "--json", "--threads", 1))
        ours = without_timing(line)
        assert ours.pop("id") == line["id"] and ours.pop("image") == line["image"]
        assert ours.pop("truth")["position_m"] and ours.pop("translation_error_m") >= 0
        assert ours.pop("fov_source") == "fov_deg" and expected.pop("fov_source") == "--fov"
        assert ours == without_timing(expected)


def test_list_with_caches_and_errors(testset):
    cache = testset / "home_8.cache"
    cli("prepare", testset / "home_8", "--model", MODEL, "--out", cache, "--threads", 1)
    photos = sorted((testset / "set").glob("home_*/2D_rendering/*/perspective/*/*/rgb_rawlight.png"))
    a = next(p for p in photos if "home_7" in str(p))
    b = next(p for p in photos if "home_8" in str(p))
    listing = testset / "photos.txt"
    listing.write_text(f"# two buildings\n{a}\tscene=home_7\tfov=90\tgt=1,2,1.4,30\n"
                       f"{b}\tcache=home_8.cache\tfov=90\n"
                       f"missing.png\tcache=home_8.cache\tfov=90\n")
    out = testset / "list.jsonl"
    run = batch("--scheduler", "local", "--workers", 2, "--model", MODEL, "--list", listing,
                "--out", out)
    assert run.returncode == 1  # one photo failed, as spvloc localize batches report
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    assert [Path(x["id"]).name for x in lines] == ["rgb_rawlight.png", "rgb_rawlight.png",
                                                   "missing.png"]
    assert lines[0]["error"]["translation_m"] >= 0  # gt= gives the CLI's error object
    assert lines[1]["candidates"] and lines[1]["candidates"][0]["room"] is not None
    assert "missing.png" in lines[2]["error"]
    expected = json.loads(cli("localize", "--scene", testset / "home_7", "--model", MODEL,
                              "--image", a, "--fov", 90, "--gt", "1,2,1.4,30", "--json",
                              "--threads", 1))
    ours = without_timing(lines[0])
    del ours["id"], ours["image"]
    ours.pop("fov_source"), expected.pop("fov_source")
    assert ours == without_timing(expected)


@pytest.mark.parametrize("content,message", [
    ("a.png\tfov=90\n", "give the photo's building as one of scene=DIR or cache=FILE"),
    ("a.png\tscene=x\tfocal=24\n", "line 1: unknown field 'focal=24'"),
    ("a.png\tscene=x\tfov=abc\n", "line 1 fov= 'abc' is not a finite number"),
    ("# nothing\n", "names no photo"),
])
def test_bad_lists_are_refused(tmp_path, content, message):
    listing = tmp_path / "bad.txt"
    listing.write_text(content)
    run = batch("--scheduler", "local", "--model", MODEL, "--list", listing,
                "--out", tmp_path / "o.jsonl")
    assert run.returncode != 0 and message in run.stderr
    assert not (tmp_path / "o.jsonl").exists()
