"""The Python API (python/spvloc) against `spvloc localize --json`: the same photo, scene, cache
and model give the same dict, errors name what is wrong, and the GIL is released while it works.
Needs the built module and CLI (ctest `python_api` sets PYTHONPATH and SPVLOC_BUILD_DIR)."""
import csv
import json
import os
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import spvloc
from api_support import BUILD, MODEL, run_cli, without_timing

def assert_close(a, b, tol=1e-5, where="result"):
    """a == b, floats within `tol` (a cache stores reference positions as float32)."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            assert_close(a[k], b[k], tol, f"{where}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_close(x, y, tol, f"{where}[{i}]")
    elif isinstance(a, float):
        assert abs(a - b) <= tol, f"{where}: {a} != {b}"
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


@pytest.fixture(scope="module")
def home(tmp_path_factory):
    """A generated home with RGB panoramas, one FoV-90 test query and a reference cache."""
    root = tmp_path_factory.mktemp("api")
    scene = root / "home_7"
    run_cli("synth", "--seed", 7, "--out", scene)
    run_cli("testset", scene, "--out", root / "set", "--fov", 90, "--seed", 1)
    with open(root / "set" / "testset.csv") as f:
        row = next(csv.DictReader(f))
    query = root / "set" / row["path"] / "rgb_rawlight.png"
    cache = root / "cache.safetensors"
    prepared = run_cli("prepare", scene, "--model", MODEL, "--out", cache, "--threads", 1)
    pano = next(scene.glob("2D_rendering/*/panorama/full/rgb_rawlight.png"))
    return {"scene": scene, "query": query, "cache": cache, "pano": pano, "root": root,
            "prepared": prepared}


@pytest.fixture(scope="module")
def from_scene(home):
    return spvloc.Localizer(MODEL, scene=home["scene"], threads=1)


def test_localize_equals_cli(home, from_scene):
    image = spvloc.read_image(str(home["query"]))
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    ours = from_scene.localize(image, fov_deg=90.0, top=3, gt=(1.0, 2.0, 1.4, 30.0))
    cli = json.loads(run_cli("localize", "--scene", home["scene"], "--model", MODEL, "--image",
                             home["query"], "--fov", 90, "--top", 3, "--json", "--threads", 1,
                             "--gt", "1,2,1.4,30"))
    assert ours["fov_source"] == "fov_deg" and cli["fov_source"] == "--fov"
    ours.pop("fov_source"), cli.pop("fov_source")
    assert without_timing(ours) == without_timing(cli)
    assert len(ours["candidates"]) == 3
    assert set(ours["timing_ms"]) >= {"encode_query", "score", "total"}
    assert from_scene.prepare_ms > 0 and from_scene.references > 0
    # The shipped file's configuration, as the CLI's prepare reports it ("model 'mini-q256' …").
    assert f"model '{from_scene.architecture}' " in home["prepared"] and from_scene.has_scene


def test_cache_equals_scene(home, from_scene):
    image = spvloc.read_image(str(home["query"]))
    cached = spvloc.Localizer(MODEL, cache=home["cache"], threads=1)
    assert cached.references == from_scene.references and cached.prepare_ms == 0
    assert Path(cached.scene_path) == home["scene"].resolve()
    a = cached.localize(image, 90.0, protocol="paper", top=5)
    b = from_scene.localize(image, 90.0, protocol="paper", top=5)
    assert_close(without_timing(a), without_timing(b))
    assert len(a["candidates"]) == 5
    # Without the scene: no verification, rooms unknown.
    bare = spvloc.Localizer(MODEL, cache=home["cache"], load_scene=False, threads=1)
    assert not bare.has_scene
    c = bare.localize(image, 90.0, protocol="paper", top=5)
    assert [x["position_m"] for x in c["candidates"]] == [x["position_m"] for x in a["candidates"]]
    assert all(x["room"] is None for x in c["candidates"])
    with pytest.raises(spvloc.Error, match="verification needs the scene"):
        bare.localize(image, 90.0)


def test_listed_positions(home):
    """References where the caller lists them (a ListedGrid): here the home's capture points,
    in either order."""
    points = [[float(v) / 1000 for v in cam.read_text().split()]
              for cam in sorted(home["scene"].glob("2D_rendering/*/panorama/camera_xyz.txt"))]
    assert len(points) >= 2
    image = spvloc.read_image(str(home["query"]))
    listed = spvloc.Localizer(MODEL, scene=home["scene"], positions=points, threads=1)
    backwards = spvloc.Localizer(MODEL, scene=home["scene"], positions=points[::-1], threads=1)
    assert listed.references == backwards.references == len(points)
    a = listed.localize(image, 90.0, protocol="paper", top=len(points))
    b = backwards.localize(image, 90.0, protocol="paper", top=len(points))
    assert sorted(c["reference_index"] for c in a["candidates"]) == list(range(len(points)))
    n = len(points) - 1
    assert [(n - c["reference_index"], c["score"]) for c in b["candidates"]] == \
        [(c["reference_index"], c["score"]) for c in a["candidates"]]
    with pytest.raises(ValueError, match=r"positions\[1\]: expected \(x, y, z\)"):
        spvloc.Localizer(MODEL, scene=home["scene"], positions=[points[0], points[0][:2]])
    with pytest.raises(spvloc.Error, match=r"listed grid: position 1 at \(1000.0+, .*any room"):
        spvloc.Localizer(MODEL, scene=home["scene"], positions=[points[0], [1000.0, 0.0, 1.4]])
    with pytest.raises(spvloc.Error, match="listed grid: no position given"):
        spvloc.Localizer(MODEL, scene=home["scene"], positions=[])
    with pytest.raises(ValueError, match="grid, grid_step and height are for a lattice"):
        spvloc.Localizer(MODEL, scene=home["scene"], positions=points, grid_step=2.0)
    with pytest.raises(ValueError, match="a cache holds references prepared with its own grid"):
        spvloc.Localizer(MODEL, cache=home["cache"], positions=points)


def test_bf16_precision(home, from_scene):
    """precision="bf16": the convolutions in bf16 (fp32 where the build lacks the kernel); the
    same references, scores within bf16 rounding of fp32's."""
    image = spvloc.read_image(str(home["query"]))
    bf16 = spvloc.Localizer(MODEL, scene=home["scene"], threads=1, precision="bf16")
    assert from_scene.precision == "fp32" and bf16.precision in ("bf16", "fp32")
    assert bf16.references == from_scene.references
    a = bf16.localize(image, 90.0, protocol="paper", top=from_scene.references)
    b = from_scene.localize(image, 90.0, protocol="paper", top=from_scene.references)
    scores = {c["reference_index"]: c["score"] for c in b["candidates"]}
    assert all(abs(c["score"] - scores[c["reference_index"]]) < 0.05 for c in a["candidates"])
    with pytest.raises(ValueError, match="precision: expected 'fp32' or 'bf16', got 'fp16'"):
        spvloc.Localizer(MODEL, scene=home["scene"], precision="fp16")


def test_panorama_equals_cli(home, from_scene):
    pano = spvloc.read_image(str(home["pano"]))
    ours = from_scene.localize_panorama(pano, views=4)
    cli = json.loads(run_cli("localize", "--scene", home["scene"], "--model", MODEL, "--image",
                             home["pano"], "--panorama", "--views", 4, "--json", "--threads", 1))
    assert ours["panorama"] is True and ours["views"] == 4
    assert without_timing(ours) == without_timing(cli)


def test_localize_file(home, from_scene):
    a = spvloc.localize_file(from_scene, home["query"], fov_deg=90.0, protocol="paper")
    b = from_scene.localize(spvloc.read_image(str(home["query"])), 90.0, protocol="paper")
    assert without_timing(a) == without_timing(b)
    with pytest.raises(spvloc.Error, match=r"\.png: no FoV: give fov_deg"):
        spvloc.localize_file(from_scene, home["query"])


def test_bad_input_is_named(home, from_scene):
    image = spvloc.read_image(str(home["query"]))
    with pytest.raises(TypeError, match="image: expected a uint8 array.*float32"):
        from_scene.localize(image.astype(np.float32) / 255, 90.0)
    with pytest.raises(ValueError, match=r"image: expected shape \(H, W, 3\).*\(128, 128\)"):
        from_scene.localize(np.zeros((128, 128), np.uint8), 90.0)
    with pytest.raises(ValueError, match="fov_deg: 180.0+ must lie in"):
        from_scene.localize(image, 180.0)
    with pytest.raises(spvloc.Error, match="protocol must be 'recommended' or 'paper'"):
        from_scene.localize(image, 90.0, protocol="fast")
    with pytest.raises(spvloc.Error, match="top must be at least 1, got 0"):
        from_scene.localize(image, 90.0, top=0)
    with pytest.raises(ValueError, match="gt: expected"):
        from_scene.localize(image, 90.0, gt=(1.0, 2.0))
    with pytest.raises(spvloc.Error, match="twice as wide as high"):
        from_scene.localize_panorama(image)
    with pytest.raises(ValueError, match="exactly one of scene= or cache="):
        spvloc.Localizer(MODEL)
    with pytest.raises(ValueError, match="a cache holds references prepared with its own grid"):
        spvloc.Localizer(MODEL, cache=home["cache"], grid_step=2.0)
    missing = home["root"] / "missing.safetensors"
    with pytest.raises(spvloc.Error, match="missing.safetensors"):
        spvloc.Localizer(missing, cache=home["cache"])
    with pytest.raises(spvloc.Error, match="nowhere"):
        spvloc.read_image(str(home["root"] / "nowhere.png"))
    # The input is not modified.
    before = image.copy()
    from_scene.localize(image, 90.0, protocol="paper")
    assert np.array_equal(image, before)


def test_gil_is_released(home, from_scene):
    """While one thread localizes a panorama (8 crops, ~1 s), the main thread keeps running:
    with the GIL held it would stall for the whole call."""
    pano = spvloc.read_image(str(home["pano"]))
    window = {}

    def work():
        window["start"] = time.monotonic()
        from_scene.localize_panorama(pano)
        window["end"] = time.monotonic()

    worker = threading.Thread(target=work)
    ticks = []
    worker.start()
    while worker.is_alive():
        ticks.append(time.monotonic())
    worker.join()
    inside = [t for t in ticks if window["start"] <= t <= window["end"]]
    length = window["end"] - window["start"]
    assert length > 0.2 and len(inside) > 2
    gaps = np.diff([window["start"], *inside, window["end"]])
    assert gaps.max() < 0.5 * length, f"main thread stalled {gaps.max():.3f} s of {length:.3f} s"


def test_threads_share_one_localizer(home, from_scene):
    """Calls from several threads are serialised on one Localizer: each gets its own result."""
    image = spvloc.read_image(str(home["query"]))
    expected = without_timing(from_scene.localize(image, 90.0, protocol="paper"))
    results = [None] * 3

    def work(i):
        results[i] = without_timing(from_scene.localize(image, 90.0, protocol="paper"))

    threads = [threading.Thread(target=work, args=(i,)) for i in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == [expected] * 3


def test_cmake_install(tmp_path):
    """`cmake --install` puts the package where the interpreter of its prefix finds it."""
    run = subprocess.run(["cmake", "--install", str(BUILD), "--prefix", str(tmp_path)],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    site = next(tmp_path.glob("lib/python3.*/dist-packages"))
    assert {p.name.split(".")[0] for p in (site / "spvloc").iterdir()} >= {"__init__", "_core"}
    probe = subprocess.run(
        ["/usr/bin/python3", "-c", "import spvloc; print(spvloc.__file__, spvloc.Localizer)"],
        capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(site)}, cwd=tmp_path)
    assert probe.returncode == 0, probe.stderr
    assert str(site / "spvloc" / "__init__.py") in probe.stdout
