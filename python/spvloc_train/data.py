# SPDX-License-Identifier: Apache-2.0
"""Online training data: batches synthesised by the C++ module `spvloc_py`, augmented here.

One call of `spvloc_py.make_batch` generates a whole batch (homes, query photo, reference
panoramas, viewport masks and boxes, pose targets) on its thread team and without the GIL; this module
turns its numpy arrays into torch tensors, applies the reference's query augmentation
(official-spvloc.md section 5) and ImageNet normalisation, and builds the fixed validation set.
"""
from __future__ import annotations

import csv
import glob
import importlib
import json
import os
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
import torchvision.io
import torchvision.transforms as T

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
#: Query normalisations (nn::QueryNormalization); per-image standardisation divides by at least
#: PER_IMAGE_STD_FLOOR ([0, 1] units, localize::per_image_std_floor).
QUERY_NORMALIZATIONS = ("imagenet", "per_image")
PER_IMAGE_STD_FLOOR = 0.02

_REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def import_binding():
    """Imports the compiled module `spvloc_py`.

    Looks on sys.path first, then in $SPVLOC_BUILD_DIR/python, then in <repo>/build*/python
    (newest first). Raises ImportError with the places searched when it is not built.
    """
    try:
        return importlib.import_module("spvloc_py")
    except ImportError:
        pass
    candidates = []
    if os.environ.get("SPVLOC_BUILD_DIR"):
        candidates.append(os.path.join(os.environ["SPVLOC_BUILD_DIR"], "python"))
    found = glob.glob(os.path.join(_REPO_ROOT, "build*", "python", "spvloc_py*.so"))
    found.sort(key=os.path.getmtime, reverse=True)
    candidates += [os.path.dirname(f) for f in found]
    for d in candidates:
        if glob.glob(os.path.join(d, "spvloc_py*.so")):
            sys.path.insert(0, d)
            return importlib.import_module("spvloc_py")
    raise ImportError("spvloc_py is not built: configure with -DSPVLOC_BUILD_PYTHON=ON and build "
                      "the target spvloc_py (searched sys.path, $SPVLOC_BUILD_DIR/python, "
                      f"{_REPO_ROOT}/build*/python)")


@dataclass
class DataConfig:
    """Training-data settings (the `data:` section of a training YAML)."""

    train_seed_start: int = 0  # training homes are seeds [start, start + train_homes)
    train_homes: int = 100000
    val_seed_start: int = 10_000_000  # disjoint from every training seed
    val_homes: int = 8
    val_queries_per_home: int = 4
    val_grid_step_m: float = 1.2
    val_grid_height_m: float = 1.4
    furnished_prob: float = 0.5
    fov_deg: tuple = (45.0, 135.0)
    pitch_range_deg: int = 10
    roll_range_deg: int = 10
    valid_yaw: bool = True
    capture_height_m: tuple = (1.2, 1.8)
    near_samples: int = 4
    far_samples: int = 1
    pano_offsets_m: tuple = (1.4, 1.4, 0.3)
    filter_samples: bool = True
    threads: int = 0  # threads of the generator (0: library default)
    # The photo is rendered at photo_size² (0: the query size) and resized to the query size
    # with an antialiased filter, as test crops (320²) are: band-limited like real photos.
    photo_size: int = 0
    # With this probability the FoV comes from fov_focus_deg instead of fov_deg.
    fov_focus_prob: float = 0.0
    fov_focus_deg: tuple = (75.0, 105.0)
    home_max_rooms: int = 10  # the generator's room-count upper bound for training homes
    # Share of training homes redrawn in the plain finish of real apartments (white paint,
    # painted doors, light floors; scene::apply_plain_finish), decided per home seed.
    plain_finish_prob: float = 0.0
    # Share of query photos with extra bounce light drawn from [0, fill_light_max]
    # (render::PhotoOptions::fill_light): real interiors are lit more evenly than our lamps
    # and windows light them, and the network must not read the room from its shading.
    fill_light_prob: float = 0.0
    fill_light_max: float = 1.0
    # Share of query photos with sunlight through the windows, of a strength drawn from
    # [0, sun_max] (render::PhotoOptions::sun): the bright patches of daylit rooms, which the
    # network must not take for windows.
    sun_prob: float = 0.0
    sun_max: float = 6.0
    # Share of query photos with daylight from their room's windows, of a strength drawn from
    # [0, window_light_max] (render::PhotoOptions::window_light).
    window_light_prob: float = 0.0
    window_light_max: float = 2.0
    # Share of query photos with glass doors, a share of the home's doors drawn from
    # [0, glass_door_max] (render::PhotoOptions::glass_doors): real balcony and patio doors
    # are glass, and the network must not take them for windows.
    glass_door_prob: float = 0.0
    glass_door_max: float = 1.0
    # Queries per home in a batch: batch_size / queries_per_home homes, so that each query
    # also meets the other queries' panoramas of other rooms (wrong-room negatives).
    queries_per_home: int = 1
    # Validation on a test set cut by `spvloc testset` (scripts/make_testset.sh) from generated
    # homes (folders home_<seed>), instead of val_homes direct renders; "" keeps those.
    val_testset: str = ""
    # How queries become network input (normalise_query; written into exported weights as
    # `query_normalization`): "imagenet" (the reference) or "per_image".
    query_normalization: str = "imagenet"

    def __post_init__(self):
        if self.query_normalization not in QUERY_NORMALIZATIONS:
            raise ValueError(f"data.query_normalization {self.query_normalization!r}: expected "
                             f"one of {', '.join(QUERY_NORMALIZATIONS)}")
        if self.train_seed_start + self.train_homes > self.val_seed_start and \
                self.val_seed_start + self.val_homes > self.train_seed_start:
            raise ValueError(f"data: validation seeds [{self.val_seed_start}, "
                             f"{self.val_seed_start + self.val_homes}) overlap the training seeds "
                             f"[{self.train_seed_start}, {self.train_seed_start + self.train_homes})")


def sampler_options(data: DataConfig, query_size: int, pano_size=(128, 256), train=True) -> dict:
    """Keyword arguments of `spvloc_py.make_batch` for a data config and model input sizes."""
    return dict(query_size=int(query_size), pano_height=int(pano_size[0]),
                pano_width=int(pano_size[1]), fov_min_deg=float(data.fov_deg[0]),
                fov_max_deg=float(data.fov_deg[1]), pitch_range_deg=int(data.pitch_range_deg),
                roll_range_deg=int(data.roll_range_deg), valid_yaw=bool(data.valid_yaw),
                furnished_prob=float(data.furnished_prob),
                capture_min_m=float(data.capture_height_m[0]),
                capture_max_m=float(data.capture_height_m[1]), near_samples=int(data.near_samples),
                far_samples=int(data.far_samples) if train else 0,
                offsets_m=tuple(float(v) for v in data.pano_offsets_m),
                filter_samples=bool(data.filter_samples) if train else True,
                threads=int(data.threads), photo_size=int(data.photo_size),
                fov_focus_prob=float(data.fov_focus_prob),
                fov_focus_deg=tuple(float(v) for v in data.fov_focus_deg),
                home_max_rooms=int(data.home_max_rooms),
                plain_finish_prob=float(data.plain_finish_prob),
                fill_light_prob=float(data.fill_light_prob),
                fill_light_max=float(data.fill_light_max),
                sun_prob=float(data.sun_prob), sun_max=float(data.sun_max),
                window_light_prob=float(data.window_light_prob),
                window_light_max=float(data.window_light_max),
                glass_door_prob=float(data.glass_door_prob),
                glass_door_max=float(data.glass_door_max))


class QueryAugmentation:
    """The reference's query augmentation, applied per image of a batch (section 5):
    ColorJitter brightness 0.5, contrast 0.3, saturation 0.3 (each p = 0.33), then
    GaussianBlur k = 3, σ ∈ [0.1, 2] (p = 0.2). Uses torch's global RNG.

    `photo` adds a camera's pipeline after it (beyond the reference, docs/training.md), each
    step with p = 0.3: lens vignetting (radial falloff, up to 40 % at the corners), sensor noise
    (shot noise ∝ sqrt(intensity) plus read noise, σ up to 0.03), white balance (channel gains
    0.85-1.15), tone curve (γ 0.7-1.4) and JPEG compression (quality 30-90). Renders are clean
    where photos are not: the photoreal Structured3D crops score half of our renders."""

    def __init__(self, enabled: bool = True, photo: bool = False):
        self.enabled = enabled
        self.photo = photo
        self.transform = T.Compose([
            T.RandomApply([T.ColorJitter(brightness=0.5)], p=0.33),
            T.RandomApply([T.ColorJitter(contrast=0.3)], p=0.33),
            T.RandomApply([T.ColorJitter(saturation=0.3)], p=0.33),
            T.RandomApply([T.GaussianBlur(kernel_size=3, sigma=(0.1, 2.0))], p=0.2),
        ])

    @staticmethod
    def _uniform(lo: float, hi: float) -> float:
        return lo + (hi - lo) * float(torch.rand(()))

    def camera(self, im: torch.Tensor) -> torch.Tensor:
        """The photo pipeline on one (3, H, W) image in [0, 1]."""
        p = 0.3
        if float(torch.rand(())) < p:  # vignetting: 1 - v r^2, r = 1 at the corners
            h, w = im.shape[-2:]
            y = torch.linspace(-1.0, 1.0, h).view(h, 1)
            x = torch.linspace(-1.0, 1.0, w).view(1, w)
            im = im * (1.0 - self._uniform(0.0, 0.4) * (x * x + y * y) / 2.0)
        if float(torch.rand(())) < p:  # shot + read noise
            shot, read = self._uniform(0.0, 0.03), self._uniform(0.0, 0.01)
            im = im + torch.randn_like(im) * (shot * im.clamp(min=0).sqrt() + read)
        if float(torch.rand(())) < p:  # white balance
            im = im * torch.empty(3, 1, 1).uniform_(0.85, 1.15)
        if float(torch.rand(())) < p:  # tone curve
            im = im.clamp(0.0, 1.0).pow(self._uniform(0.7, 1.4))
        im = im.clamp(0.0, 1.0)
        if float(torch.rand(())) < p:  # JPEG
            quality = int(self._uniform(30.0, 90.0))
            u8 = (im * 255.0).round().to(torch.uint8)
            jpeg = torchvision.io.encode_jpeg(u8, quality=quality)
            im = torchvision.io.decode_jpeg(jpeg).float().div(255.0)
        return im

    def __call__(self, images: torch.Tensor) -> torch.Tensor:
        """images: (B, 3, H, W) float in [0, 1]."""
        if not self.enabled:
            return images
        out = [self.transform(im) for im in images]
        if self.photo:
            out = [self.camera(im) for im in out]
        return torch.stack(out)


def normalise_query(images: torch.Tensor, mode: str = "imagenet") -> torch.Tensor:
    """Network input of (B, 3, H, W) images in [0, 1]: "imagenet" subtracts the ImageNet mean
    and divides by its standard deviation (the reference); "per_image" standardises each
    channel of each image to zero mean and unit standard deviation (at least
    PER_IMAGE_STD_FLOOR), so that exposure, contrast and white balance do not reach the network
    (beyond the reference: real photos are brighter and greyer than renders)."""
    if mode == "per_image":
        mean = images.mean(dim=(2, 3), keepdim=True)
        std = images.std(dim=(2, 3), unbiased=False, keepdim=True)
        return (images - mean) / std.clamp(min=PER_IMAGE_STD_FLOOR)
    if mode != "imagenet":
        raise ValueError(f"query normalisation {mode!r}: expected one of "
                         f"{', '.join(QUERY_NORMALIZATIONS)}")
    mean = torch.tensor(IMAGENET_MEAN, dtype=images.dtype).view(1, 3, 1, 1)
    std = torch.tensor(IMAGENET_STD, dtype=images.dtype).view(1, 3, 1, 1)
    return (images - mean) / std


def query_to_tensor(rgb: np.ndarray, size: int | None = None) -> torch.Tensor:
    """(B, H, W, 3) uint8 RGB -> (B, 3, S, S) float in [0, 1], resized to `size` (default: as
    it is) with the antialiased bilinear filter the localizer applies to test crops."""
    q = torch.from_numpy(np.ascontiguousarray(rgb)).permute(0, 3, 1, 2).float().div_(255.0)
    if size is not None and tuple(q.shape[-2:]) != (size, size):
        q = F.interpolate(q, size=(size, size), mode="bilinear", align_corners=False,
                          antialias=True).clamp_(0.0, 1.0)
    return q


def negative_pairs(raw: dict) -> tuple:
    """Wrong-room negatives of a batch: (query index, pano index) of every panorama of another
    query of the same home that lies in another room than the query (its viewport is empty by
    the reference's rule). Panoramas in the query's room are left out (their viewport is not
    known). Pano indices count in the flattened (B*K) order."""
    seeds, room, pano_room = raw["home_seed"], raw["query_room"], raw["pano_room"]
    b, k = pano_room.shape
    qi, pi = [], []
    for i in range(b):
        for j in range(b):
            if j == i or seeds[j] != seeds[i]:
                continue
            for r in range(k):
                if pano_room[j, r] >= 0 and pano_room[j, r] != room[i]:
                    qi.append(i)
                    pi.append(j * k + r)
    return (torch.tensor(qi, dtype=torch.long), torch.tensor(pi, dtype=torch.long))


def to_training_tensors(raw: dict, augment: QueryAugmentation | None,
                        normalization: str = "imagenet") -> dict:
    """Torch tensors of one synthesised batch (B queries, K reference panoramas each).

    Returns query (B,3,S,S) normalised, query_semantic (B,S,S) int64, query_normal (B,3,S,S),
    fov (B,), pano (B*K,1,H,W) class ids as float, mask (B*K,H,W) float, box (B*K,4),
    box_label (B*K,), delta_t (B*K,3) metres, near (B*K,) bool, log_q (B,3), negative_pairs
    (query index (M,), pano index (M,)) (negative_pairs() above).
    """
    q = query_to_tensor(raw["query_rgb"], raw["query_semantic"].shape[1])
    if augment is not None:
        q = augment(q)
    b, k = raw["pano_semantic"].shape[:2]
    h, w = raw["pano_semantic"].shape[2:]
    t = torch.from_numpy
    return dict(
        query=normalise_query(q, normalization),
        query_semantic=t(raw["query_semantic"].astype(np.int64)),
        query_normal=t(np.ascontiguousarray(raw["query_normal"])).permute(0, 3, 1, 2).contiguous(),
        fov=t(raw["fov_rad"].astype(np.float32)),
        pano=t(raw["pano_semantic"].reshape(b * k, 1, h, w).astype(np.float32)),
        mask=t(raw["viewport_mask"].reshape(b * k, h, w).astype(np.float32)),
        box=t(raw["box"].reshape(b * k, 4).astype(np.float32)),
        box_label=t(raw["box_label"].reshape(b * k).astype(np.int64)),
        delta_t=t(raw["delta_t"].reshape(b * k, 3).astype(np.float32)),
        near=t(raw["near"].reshape(b * k).astype(bool)),
        log_q=t(raw["log_q"].astype(np.float32)),
        negative_pairs=negative_pairs(raw),
        panos_per_query=k,
    )


class OnlineBatches:
    """Deterministic stream of training batches: batch `step` depends only on (seed, step, rank),
    so a resumed run sees the same data as an uninterrupted one. Each `rank` of a distributed
    run draws its own stream; rank 0's is the single-process one."""

    def __init__(self, data: DataConfig, query_size: int, batch_size: int, seed: int,
                 augment: bool = True, pano_size=(128, 256), photo_augment: bool = False,
                 rank: int = 0):
        self.sp = import_binding()
        self.data = data
        self.batch_size = batch_size
        self.seed = seed
        self.rank = rank
        self.options = sampler_options(data, query_size, pano_size, train=True)
        self.augment = QueryAugmentation(augment, photo_augment)
        if data.queries_per_home < 1 or batch_size % data.queries_per_home:
            raise ValueError(f"data.queries_per_home {data.queries_per_home} must divide "
                             f"train.batch_size {batch_size}")

    def key(self, *parts: int) -> list:
        """The RNG key of (seed, *parts) on this rank."""
        return [self.seed, *parts] + ([self.rank] if self.rank else [])

    def home_seeds(self, step: int, attempt: int = 0) -> list:
        """The batch's home seeds: batch_size / queries_per_home homes, each repeated."""
        rng = np.random.default_rng(self.key(step, attempt))
        per = self.data.queries_per_home
        homes = rng.integers(0, self.data.train_homes, self.batch_size // per)
        return [int(self.data.train_seed_start + s) for s in homes for _ in range(per)]

    def raw(self, step: int) -> dict:
        """The binding's numpy arrays of batch `step`. A home the generator or renderers reject
        (spvloc_py.Error) is replaced by drawing the batch's homes again (attempt 1, 2, ...)."""
        sample_seed = int(np.random.default_rng(self.key(step, 1 << 20)).integers(0, 2**62))
        for attempt in range(8):
            try:
                return self.sp.make_batch(self.home_seeds(step, attempt), sample_seed,
                                          **self.options)
            except self.sp.Error as e:
                error = e
                print(f"batch {step}: {e}; drawing other homes", file=sys.stderr)
        raise error

    def batch(self, step: int, raw: dict | None = None) -> dict:
        """Training tensors of batch `step` (from `raw` when it was synthesised already)."""
        # The augmentation RNG, reproducible.
        torch.manual_seed(self.seed * 1_000_003 + step + self.rank * (1 << 40))
        return to_training_tensors(self.raw(step) if raw is None else raw, self.augment,
                                   self.data.query_normalization)

    def stream(self, start: int, prefetch: bool = True):
        """Yields (step, batch) from `start` on. With `prefetch`, batch step + 1 is synthesised
        in a background thread (the C++ code releases the GIL) while step trains."""
        if not prefetch:
            step = start
            while True:
                yield step, self.batch(step)
                step += 1
        with ThreadPoolExecutor(max_workers=1) as pool:
            pending = pool.submit(self.raw, start)
            step = start
            while True:
                raw = pending.result()
                pending = pool.submit(self.raw, step + 1)
                yield step, self.batch(step, raw)
                step += 1


@dataclass
class ValHome:
    """One held-out home: its query images and poses, and its reference grid."""

    seed: int
    query: torch.Tensor  # (Q,3,S,S) normalised, no augmentation
    fov: torch.Tensor  # (Q,)
    position_m: np.ndarray  # (Q,3)
    log_q: np.ndarray  # (Q,3)
    grid_m: np.ndarray  # (G,3)
    grid_pano: torch.Tensor  # (G,1,H,W) class ids


def _grid_panoramas(home, data: DataConfig, pano_size) -> tuple:
    """A validation home's reference grid and its semantic panoramas (G,1,H,W) as float."""
    grid = np.asarray(home.grid(data.val_grid_step_m, data.val_grid_height_m), np.float64)
    panos = np.stack([home.render_semantic_panorama(p, pano_size[0], pano_size[1])
                      for p in grid]) if len(grid) else np.zeros((0, *pano_size), np.uint8)
    return grid, torch.from_numpy(panos[:, None].astype(np.float32))


def testset_validation(data: DataConfig, query_size: int, pano_size=(128, 256)) -> list:
    """Validation homes from a test set folder cut by `spvloc testset` from generated homes
    (scripts/make_testset.sh): every row's crop, resized to the query size as the localizer
    does, its pose (panorama position, corrected-roll angles) and the home's grid. Raises
    ValueError naming the file and row for a malformed set."""
    sp = import_binding()
    root = data.val_testset
    table = os.path.join(root, "testset.csv")
    meta_path = os.path.join(root, "testset.json")
    if not os.path.isfile(table) or not os.path.isfile(meta_path):
        raise ValueError(f"data.val_testset {root!r}: no testset.csv and testset.json "
                         "(make one with scripts/make_testset.sh)")
    with open(meta_path) as f:
        meta = json.load(f)
    if meta.get("roll_axis") != "corrected":
        raise ValueError(f"{meta_path}: roll_axis {meta.get('roll_axis')!r}, the trainer's "
                         "targets use 'corrected'")
    rows: dict = {}
    with open(table, newline="") as f:
        for n, row in enumerate(csv.DictReader(f), start=2):
            name = os.path.basename(os.path.normpath(row.get("scene") or ""))
            if not name.startswith("home_") or not name[5:].isdigit():
                raise ValueError(f"{table}:{n}: scene {row.get('scene')!r} is not a generated "
                                 "home folder home_<seed>")
            seed = int(name[5:])
            if data.train_seed_start <= seed < data.train_seed_start + data.train_homes:
                raise ValueError(f"{table}:{n}: home {seed} is a training home (seeds "
                                 f"[{data.train_seed_start}, "
                                 f"{data.train_seed_start + data.train_homes}))")
            rows.setdefault(seed, []).append((n, row))
    homes = []
    for home_seed, items in sorted(rows.items()):
        home = sp.Home(home_seed)
        grid, grid_pano = _grid_panoramas(home, data, pano_size)
        if len(grid) == 0:
            continue
        images, fov, pos, logq = [], [], [], []
        for n, row in items:
            try:
                image = torchvision.io.read_image(os.path.join(root, row["path"],
                                                               "rgb_rawlight.png"),
                                                  torchvision.io.ImageReadMode.RGB)
                fov.append(np.radians(float(row["fov"])))
                pos.append([float(row[c]) / 1000.0 for c in ("x", "y", "z")])
                logq.append(sp.rotation_target(float(row["yaw"]), float(row["pitch"]),
                                               float(row["roll"])))
            except (KeyError, ValueError, RuntimeError) as e:
                raise ValueError(f"{table}:{n}: {e}") from None
            images.append(image.permute(1, 2, 0).numpy())
        homes.append(ValHome(
            seed=home_seed, query=normalise_query(query_to_tensor(np.stack(images), query_size),
                                                  data.query_normalization),
            fov=torch.tensor(fov, dtype=torch.float32), position_m=np.asarray(pos, np.float64),
            log_q=np.asarray(logq, np.float64), grid_m=grid, grid_pano=grid_pano))
    return homes


def validation_set(data: DataConfig, query_size: int, seed: int, pano_size=(128, 256)) -> list:
    """Fixed validation homes (seeds disjoint from training): a few queries each, and semantic
    panoramas on a per-home grid (step val_grid_step_m, absolute height val_grid_height_m, each
    rendered with its own room only). No augmentation (the reference's test loader has none)."""
    if data.val_testset:
        return testset_validation(data, query_size, pano_size)
    sp = import_binding()
    options = sampler_options(data, query_size, pano_size, train=False)
    homes = []
    for i in range(data.val_homes):
        home_seed = data.val_seed_start + i
        raw = sp.make_batch([home_seed] * data.val_queries_per_home, seed * 7919 + i, **options)
        grid, grid_pano = _grid_panoramas(sp.Home(home_seed), data, pano_size)
        if len(grid) == 0:
            continue
        homes.append(ValHome(
            seed=home_seed,
            query=normalise_query(query_to_tensor(raw["query_rgb"], query_size),
                                  data.query_normalization),
            fov=torch.from_numpy(raw["fov_rad"].astype(np.float32)),
            position_m=raw["query_position"].astype(np.float64),
            log_q=raw["log_q"].astype(np.float64), grid_m=grid, grid_pano=grid_pano))
    return homes
