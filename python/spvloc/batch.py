"""Batch localization of many photos in many buildings on Dask (docs/scale.md).

    python3 -m spvloc.batch --scheduler local|ADDRESS [--workers N] --model M \\
        (--testset DIR | --list FILE) --out results.jsonl

One task per building: the worker that runs it prepares the building's references (or loads
its cache) once and localizes all of the building's photos with `spvloc.Localizer`, so every
line equals what `spvloc localize --json` prints for that photo, plus its `id` (and, for a test
set, its ground truth). `--list FILE` lines are a photo path, then tab-separated fields:
`scene=DIR` or `cache=FILE` (required: the building), `fov=DEG` (else the JPEG's EXIF focal
length) and `gt=X,Y,Z,YAW_DEG`; relative paths resolve against the list's folder, `#` starts a
comment. `--testset DIR` reads DIR/testset.csv as `spvloc testset` writes it.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field

import spvloc


@dataclass
class Photo:
    id: str
    path: str
    fov_deg: float | None = None
    gt: tuple | None = None  # (x, y, z, yaw_deg): the CLI's --gt
    truth: dict | None = None  # a test set's pose, reported beside the result


@dataclass
class Building:
    """The photos of one building and where its references come from."""
    scene: str | None = None
    cache: str | None = None
    photos: list = field(default_factory=list)

    @property
    def name(self) -> str:
        return self.scene or self.cache


def read_list(path: str) -> list:
    """The buildings of a --list file, in order of first appearance."""
    buildings: dict = {}
    base = os.path.dirname(os.path.abspath(path))
    resolve = lambda p: p if os.path.isabs(p) else os.path.normpath(os.path.join(base, p))
    with open(path) as f:
        for number, line in enumerate(f, 1):
            line = line.rstrip(" \t\r\n")
            if not line or line.startswith("#"):
                continue
            where = f"--list {path} line {number}"
            name, *fields = line.split("\t")
            photo, source = Photo(id=name, path=resolve(name)), {}
            for item in filter(None, fields):
                key, sep, value = item.partition("=")
                if not sep or key not in ("scene", "cache", "fov", "gt"):
                    raise SystemExit(f"error: {where}: unknown field '{item}' (expected scene=DIR, "
                                     "cache=FILE, fov=DEG or gt=X,Y,Z,YAW_DEG, tab-separated)")
                if key in ("scene", "cache"):
                    source[key] = resolve(value)
                elif key == "fov":
                    photo.fov_deg = number_of(value, f"{where} fov=")
                else:
                    parts = value.split(",")
                    if len(parts) != 4:
                        raise SystemExit(f"error: {where} gt=: expected X,Y,Z,YAW_DEG, got '{value}'")
                    photo.gt = tuple(number_of(v, f"{where} gt=") for v in parts)
            if len(source) != 1:
                raise SystemExit(f"error: {where}: give the photo's building as one of scene=DIR "
                                 "or cache=FILE")
            key = (source.get("scene"), source.get("cache"))
            buildings.setdefault(key, Building(*key)).photos.append(photo)
    if not buildings:
        raise SystemExit(f"error: --list {path} names no photo")
    return list(buildings.values())


def number_of(text: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise SystemExit(f"error: {where} '{text}' is not a finite number")
    return value


def read_testset(folder: str) -> list:
    """The buildings of a test set folder (testset.csv of `spvloc testset`)."""
    table = os.path.join(folder, "testset.csv")
    if not os.path.isfile(table):
        raise SystemExit(f"error: --testset: {table} does not exist (written by spvloc testset)")
    buildings: dict = {}
    with open(table) as f:
        for row in csv.DictReader(f):
            scene = os.path.normpath(os.path.join(folder, row["scene"]))
            truth = {"position_m": [float(row[k]) / 1000 for k in ("x", "y", "z")],
                     **{f"{k}_deg": float(row[k]) for k in ("yaw", "pitch", "roll")}}
            photo = Photo(id=row["path"], path=os.path.join(folder, row["path"], "rgb_rawlight.png"),
                          fov_deg=float(row["fov"]), truth=truth)
            buildings.setdefault(scene, Building(scene=scene)).photos.append(photo)
    if not buildings:
        raise SystemExit(f"error: --testset: {table} holds no query")
    return list(buildings.values())


def localize_building(model: str, building: Building, threads: int, options: dict) -> list:
    """Runs on a worker: one Localizer for the building, then each of its photos. A photo that
    fails gives a line with its error (as `spvloc localize` batches do); a building that cannot
    be prepared gives one for each of its photos."""
    try:
        if building.cache:
            loc = spvloc.Localizer(model, cache=building.cache, threads=threads)
        else:
            loc = spvloc.Localizer(model, scene=building.scene, threads=threads)
    except (spvloc.Error, ValueError) as e:
        return [{"id": p.id, "image": p.path, "error": str(e)} for p in building.photos]
    lines = []
    for p in building.photos:
        line = {"id": p.id, "image": p.path}
        try:
            line.update(spvloc.localize_file(loc, p.path, fov_deg=p.fov_deg, gt=p.gt, **options))
        except (spvloc.Error, ValueError, TypeError) as e:
            line["error"] = str(e)
        if p.truth is not None:
            line["truth"] = p.truth
            if "candidates" in line:
                est, true = line["candidates"][0]["position_m"], p.truth["position_m"]
                line["translation_error_m"] = math.dist(est, true)
        lines.append(line)
    return lines


def failed_line(line: dict) -> bool:
    """A photo that could not be localized: its "error" is a message (with a ground truth, a
    result's "error" is the CLI's error object)."""
    return isinstance(line.get("error"), str)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python3 -m spvloc.batch",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--scheduler", required=True,
                    help="'local' (a LocalCluster of --workers processes on this machine) or "
                         "the address of a running Dask scheduler (tcp://HOST:8786)")
    ap.add_argument("--workers", type=int, default=2,
                    help="worker processes of the local cluster (default 2)")
    ap.add_argument("--threads", type=int, default=1,
                    help="threads per worker for each photo (default 1)")
    ap.add_argument("--model", required=True, help="the network's weights (.safetensors)")
    source = ap.add_mutually_exclusive_group(required=True)
    source.add_argument("--testset", help="a test set folder (spvloc testset)")
    source.add_argument("--list", help="a list file: PATH<TAB>scene=DIR|cache=FILE[<TAB>fov=DEG]"
                                       "[<TAB>gt=X,Y,Z,YAW_DEG] per line")
    ap.add_argument("--out", required=True, help="the JSON Lines file to write")
    ap.add_argument("--protocol", default="recommended", choices=("recommended", "paper"),
                    help="the ranking protocol (as spvloc localize --protocol)")
    ap.add_argument("--top", type=int, help="candidates per photo (default 3)")
    args = ap.parse_args(argv)
    if args.workers < 1 or args.threads < 1:
        ap.error("--workers and --threads must be >= 1")
    if not os.path.isfile(args.model):
        ap.error(f"--model: '{args.model}' is not a file")
    if os.path.isdir(args.out):
        ap.error(f"--out: '{args.out}' is a folder")
    buildings = read_testset(args.testset) if args.testset else read_list(args.list)
    order = {p.id + "\0" + p.path: i for i, p in
             enumerate(p for b in buildings for p in b.photos)}
    options = {"protocol": args.protocol, **({"top": args.top} if args.top else {})}
    model = os.path.abspath(args.model)

    from distributed import Client, LocalCluster, as_completed

    t0 = time.time()
    if args.scheduler == "local":
        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        cluster, client = None, Client(args.scheduler)
    total = len(order)
    print(f"batch: {total} photos in {len(buildings)} buildings on "
          f"{len(client.scheduler_info()['workers'])} workers ({args.scheduler})", file=sys.stderr)
    results, done = [], 0
    try:
        futures = [client.submit(localize_building, model, b, args.threads, options, pure=False)
                   for b in buildings]
        for future in as_completed(futures):
            lines = future.result()
            results += lines
            done += len(lines)
            failed = sum(map(failed_line, results))
            print(f"batch: {done}/{total} photos ({failed} failed), {time.time() - t0:.0f} s",
                  file=sys.stderr)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    results.sort(key=lambda line: order[line["id"] + "\0" + line["image"]])
    tmp = args.out + ".tmp"
    with open(tmp, "w") as f:
        for line in results:
            f.write(json.dumps(line) + "\n")
    os.replace(tmp, args.out)
    failed = sum(map(failed_line, results))
    hits = [line["translation_error_m"] <= 1.0 for line in results if "translation_error_m" in line]
    summary = f"batch: wrote {args.out}: {total} photos, {failed} failed, {time.time() - t0:.1f} s"
    if hits:
        summary += f"; top-1 within 1 m: {100 * sum(hits) / len(hits):.1f} % of {len(hits)}"
    print(summary, file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    # Through the importable module, so that the workers unpickle its functions by reference.
    from spvloc import batch

    sys.exit(batch.main())
