# SPDX-License-Identifier: Apache-2.0
"""Trains an SPVLoc model on procedurally generated homes, with data synthesised online.

    PYTHONPATH=python /usr/bin/python3 -m spvloc_train.train --config python/configs/mini.yaml \
        --out runs/mini [--resume] [--steps N] [--device cuda]

Writes into --out: `train.log` (human-readable), `metrics.jsonl` (one JSON object per logged
step and per validation), `last.pt` (model + optimiser + scheduler + step, for --resume),
`best.pt` (best validation recall@1m) and `best.safetensors` (its export, with metadata).
See docs/training.md.
"""
from __future__ import annotations

import argparse
import collections
import copy
import dataclasses
import hashlib
import json
import math
import os
import sys
import time

import numpy as np
import torch
import yaml

from . import data as data_mod
from . import losses as losses_mod
from .model import build_model

DEFAULTS = {
    "model": "mini",
    "seed": 42,
    "data": {},
    "train": {
        "batch_size": 8,
        "steps": 20000,
        "lr": 2.5e-4,
        # The reference's MultiStepLR: gamma 0.5 at epochs 12 and 18 of 25, as run fractions.
        "milestones": [12 / 25, 18 / 25],
        "gamma": 0.5,
        "threads": 2,
        "augment": True,
        "log_every": 20,
        "val_every": 1000,
        "ckpt_every": 250,
        "decoder_loss": True,
        "prefetch": True,
        # NHWC activations: mkldnn runs the few-channel full-resolution convolutions of the
        # mini mask decoder and panorama stem 2-4x faster (training step 5.2 -> 2.4 s CPU).
        "channels_last": True,
        # bfloat16 autocast for the training forward pass: convolutions and matmuls in bf16,
        # weights, losses, gradients' accumulation and Adam in fp32. On AVX512-BF16 CPUs a
        # mini step is 2.1-2.6x faster; validation and the export stay fp32.
        "bf16": False,
        # Where the network trains: "cpu", or "cuda" / "cuda:N" on a machine with a CUDA
        # build of torch. Data synthesis stays on the CPU (data.threads).
        "device": "cpu",
        # Beyond the reference (docs/training.md): the focal loss of the wrong-room negatives
        # (data.queries_per_home > 1), weighted like classification times this factor, and an
        # InfoNCE ranking term over each query's panoramas with this weight and temperature.
        "negative_weight": 0.0,
        "ranking_weight": 0.0,
        "ranking_temperature": 1.0,
        # Viewport-mask loss on this many of each query's K pairs per step (0: all, the
        # reference); the full-resolution decoder is the costliest part of a mini step. The
        # pairs rotate with the step, so every reference slot is supervised in turn.
        "mask_pairs_per_query": 0,
        # The camera-pipeline query augmentation after the reference's (QueryAugmentation).
        "photo_augment": False,
    },
}


def _merge(base: dict, override: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in (override or {}).items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def load_config(path: str) -> dict:
    """Reads a training YAML and fills in the defaults; unknown keys raise ValueError."""
    with open(path) as f:
        return checked_config(yaml.safe_load(f) or {}, path)


def checked_config(user: dict, path: str) -> dict:
    """A config dict (from `path`) with the defaults filled in; unknown keys raise ValueError."""
    for k in user:
        if k not in DEFAULTS:
            raise ValueError(f"{path}: unknown key '{k}' (expected {sorted(DEFAULTS)})")
    for k in user.get("train", {}) or {}:
        if k not in DEFAULTS["train"]:
            raise ValueError(f"{path}: unknown key 'train.{k}'")
    fields = {f.name for f in dataclasses.fields(data_mod.DataConfig)}
    for k in user.get("data", {}) or {}:
        if k not in fields:
            raise ValueError(f"{path}: unknown key 'data.{k}'")
    return _merge(DEFAULTS, user)


def data_config(cfg: dict) -> data_mod.DataConfig:
    d = dict(cfg["data"])
    for k in ("fov_deg", "capture_height_m", "pano_offsets_m", "fov_focus_deg"):
        if k in d:
            d[k] = tuple(d[k])
    return data_mod.DataConfig(**d)


def milestones(cfg: dict) -> list:
    """Scheduler milestones in steps: the configured run fractions of train.steps."""
    steps = int(cfg["train"]["steps"])
    return [max(1, int(round(f * steps))) for f in cfg["train"]["milestones"]]


# --------------------------------------------------------------------------------------------
# Forward and losses


def training_device(name: str) -> torch.device:
    """The torch device of `train.device`; ValueError naming the key when it is not a CPU or
    CUDA device, or CUDA is asked for and this torch cannot use it."""
    try:
        device = torch.device(name)
    except (RuntimeError, TypeError) as e:
        raise ValueError(f"train.device {name!r}: not a torch device ({e})") from None
    if device.type not in ("cpu", "cuda"):
        raise ValueError(f"train.device {name!r}: expected cpu, cuda or cuda:N")
    if device.type == "cuda":
        if not torch.cuda.is_available():
            raise ValueError(f"train.device {name!r}: this torch has no usable CUDA device")
        if (device.index or 0) >= torch.cuda.device_count():
            raise ValueError(f"train.device {name!r}: only {torch.cuda.device_count()} CUDA "
                             "device(s)")
    return device


def to_device(b: dict, device: torch.device) -> dict:
    """A batch with its tensors on `device` (other entries as they are)."""
    return {k: v.to(device, non_blocking=True) if isinstance(v, torch.Tensor) else v
            for k, v in b.items()}


def image_format(x: torch.Tensor, channels_last: bool) -> torch.Tensor:
    """An NCHW image tensor in the memory format the model runs in."""
    return x.contiguous(memory_format=torch.channels_last if channels_last else
                        torch.contiguous_format)


def mask_pairs(n: int, k: int, per_query: int, step: int) -> torch.Tensor | None:
    """The pairs whose viewport mask is supervised at `step`: for each of n queries the
    `per_query` of its k pairs at slots (step + j) mod k; None for all of them (0 or >= k)."""
    if per_query <= 0 or per_query >= k:
        return None
    slots = (step + torch.arange(per_query)) % k
    return (torch.arange(n)[:, None] * k + slots[None, :]).reshape(-1)


def forward_batch(model, b: dict, channels_last: bool = False, bf16: bool = False,
                  negatives: bool = False, mask_index: torch.Tensor | None = None) -> dict:
    """Runs the network on a training batch: B queries against K panoramas each, and with
    `negatives` also on the batch's wrong-room pairs; the viewport decoder on the pairs of
    `mask_index` only (default all). With `bf16` it runs under bfloat16 autocast and returns
    the outputs as fp32, for the losses."""
    n, k = b["query"].shape[0], b["panos_per_query"]
    device = b["query"].device
    index = torch.arange(n, device=device).repeat_interleave(k)
    pairs = b.get("negative_pairs") if negatives else None
    if pairs is not None:
        pairs = tuple(p.to(device) for p in pairs)
    if mask_index is not None:
        mask_index = mask_index.to(device)
    with torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16):
        out = model(image_format(b["query"], channels_last),
                    image_format(b["pano"], channels_last), b["fov"], pano_query_index=index,
                    negative_pairs=pairs, mask_index=mask_index)
    return {name: v.float() for name, v in out.items()} if bf16 else out


def batch_losses(model, criterion, b: dict, out: dict, decoder_loss: bool,
                 ranking_temperature: float = 1.0,
                 mask_index: torch.Tensor | None = None) -> dict:
    """The reference's loss terms (official-spvloc.md section 4) of one batch, plus
    `negatives` and `ranking` when the forward ran on wrong-room pairs (forward_batch); the
    mask term over the pairs of `mask_index` (those forward_batch decoded; default all)."""
    k = b["panos_per_query"]
    gt_mask = b["mask"] if mask_index is None else b["mask"][mask_index.to(b["mask"].device)]
    terms = losses_mod.spvloc_losses(
        cls_logits=out["cls_logits"], reg=out["reg"], mask_logits=out["mask"],
        delta_t=out["delta_t"],
        log_q=out["log_q"], layout=out["layout"] if decoder_loss else None,
        gt_box=b["box"], gt_label=b["box_label"], gt_mask=gt_mask, gt_delta_t=b["delta_t"],
        near=b["near"], gt_log_q=b["log_q"].repeat_interleave(k, 0),
        gt_normal=b["query_normal"], gt_semantic=b["query_semantic"],
        anchors=model.anchors if hasattr(model, "anchors") else None)
    if "neg_cls_logits" in out:
        qi, _ = b["negative_pairs"]
        n = b["query"].shape[0]
        device = out["cls_logits"].device
        terms["negatives"] = losses_mod.negatives_loss(out["neg_cls_logits"])
        scores = torch.cat([losses_mod.retrieval_scores(out["cls_logits"]),
                            losses_mod.retrieval_scores(out["neg_cls_logits"])])
        query = torch.cat([torch.arange(n, device=device).repeat_interleave(k), qi.to(device)])
        positive = torch.cat([b["box_label"].to(device) == 1,
                              torch.zeros(qi.shape[0], dtype=torch.bool, device=device)])
        terms["ranking"] = losses_mod.ranking_loss(scores, query, positive, n,
                                                   ranking_temperature)
    return terms


def total_loss(criterion, terms: dict, tc: dict) -> torch.Tensor:
    """The reference's learned weighting of its terms plus the extension terms (train config
    negative_weight, ranking_weight)."""
    reference = {k: v for k, v in terms.items() if k in losses_mod.TERM_WEIGHTS}
    return criterion(reference) + losses_mod.extension_total(
        criterion, terms, float(tc["negative_weight"]), float(tc["ranking_weight"]))


# --------------------------------------------------------------------------------------------
# Validation


def quaternion_angle_deg(log_a: np.ndarray, log_b: np.ndarray) -> np.ndarray:
    """Rotation angle between the rotations of two half-angle log-quaternions (degrees)."""

    def exp(l):
        th = np.linalg.norm(l, axis=-1, keepdims=True)
        s = np.where(th > 1e-12, np.sin(th) / np.maximum(th, 1e-12), 1.0)
        return np.concatenate([np.cos(th), s * l], axis=-1)

    d = np.abs(np.sum(exp(log_a) * exp(log_b), axis=-1))
    return np.degrees(2.0 * np.arccos(np.clip(d, -1.0, 1.0)))


@torch.no_grad()
def localize(model, query: torch.Tensor, fov: torch.Tensor, grid_m: np.ndarray,
             grid_pano_feat: torch.Tensor):
    """Top-1 localisation of queries against pre-encoded grid panoramas: score every pano (max
    class-1 anchor probability), take the best, add its Δt. Returns positions (Q,3), log_q (Q,3)
    and the best scores (Q,)."""
    _, feat, _, _ = model.encode_query(query)
    pos, logq, score = [], [], []
    for i in range(query.shape[0]):
        c = model.correlate(feat[i:i + 1], grid_pano_feat)  # one F shared by all panoramas
        cls, _ = model.heads(c["r_star_up"])
        s = cls[..., 1].amax(dim=1)
        j = int(torch.argmax(s))
        _, _, dt, lq = model.pose(c["r_star_up"][j:j + 1], fov[i:i + 1])
        pos.append(grid_m[j] + dt[0].double().cpu().numpy())
        logq.append(lq[0].double().cpu().numpy())
        score.append(float(s[j]))
    return np.array(pos), np.array(logq), np.array(score)


@torch.no_grad()
def validate(model, homes: list, channels_last: bool = False) -> dict:
    """Top-1 recall (translation < 1 m; and < 1 m & < 30°) and medians over the < 1 m subset
    (reference section 8), over every validation query, on the model's device."""
    was_training = model.training
    model.eval()
    device = next(model.parameters()).device
    err_t, err_r = [], []
    for h in homes:
        pano_feat = model.encode_pano(image_format(h.grid_pano.to(device), channels_last))
        pos, logq, _ = localize(model, image_format(h.query.to(device), channels_last),
                                h.fov.to(device), h.grid_m, pano_feat)
        err_t.append(np.linalg.norm(pos - h.position_m, axis=1))
        err_r.append(quaternion_angle_deg(logq, h.log_q))
    model.train(was_training)
    err_t, err_r = np.concatenate(err_t), np.concatenate(err_r)
    ok = err_t < 1.0
    return {
        "val_queries": int(err_t.size),
        "recall_1m": float(ok.mean()),
        "recall_1m_30deg": float((ok & (err_r < 30.0)).mean()),
        "recall_0.5m": float((err_t < 0.5).mean()),
        "median_t_m": float(np.median(err_t[ok])) if ok.any() else float("nan"),
        "median_r_deg": float(np.median(err_r[ok])) if ok.any() else float("nan"),
        "median_t_all_m": float(np.median(err_t)),
    }


def better(a: dict, b: dict | None) -> bool:
    """Is validation result a better than b (recall@1m, then lower median error)?"""
    if b is None:
        return True
    if a["recall_1m"] != b["recall_1m"]:
        return a["recall_1m"] > b["recall_1m"]
    return a["median_t_all_m"] < b["median_t_all_m"]


def cached_validation_set(path: str, dcfg: data_mod.DataConfig, query_size: int, seed: int):
    """The validation set, from `path` when it was built for the same settings (it is
    deterministic, and rendering its grids takes a while), else built and saved there."""
    key = json.dumps([dataclasses.asdict(dcfg), query_size, seed], sort_keys=True)
    if os.path.exists(path):
        cached = torch.load(path, map_location="cpu")
        if cached.get("key") == key:
            return [data_mod.ValHome(**h) for h in cached["homes"]]
    homes = data_mod.validation_set(dcfg, query_size, seed)
    torch.save({"key": key, "homes": [dataclasses.asdict(h) for h in homes]}, path + ".tmp")
    os.replace(path + ".tmp", path)
    return homes


# --------------------------------------------------------------------------------------------
# Logging, checkpoints


class Logger:
    """Writes human-readable lines to out/train.log and stdout, metrics to out/metrics.jsonl,
    and a one-line progress bar to stderr when it is a terminal."""

    def __init__(self, out: str, total: int, quiet: bool = False):
        self.quiet = quiet  # the ranks of a distributed run other than 0 write nothing
        if not quiet:
            self.log = open(os.path.join(out, "train.log"), "a", buffering=1)
            self.metrics = open(os.path.join(out, "metrics.jsonl"), "a", buffering=1)
        self.total = total
        self.tty = sys.stderr.isatty() and not quiet
        self.t0 = time.time()
        self.s0 = None

    def line(self, text: str):
        if self.quiet:
            return
        stamp = time.strftime("%Y-%m-%d %H:%M:%S")
        if self.tty:
            sys.stderr.write("\r\033[K")
        print(f"[{stamp}] {text}", flush=True)
        self.log.write(f"[{stamp}] {text}\n")

    def record(self, entry: dict):
        if self.quiet:
            return
        self.metrics.write(json.dumps(entry) + "\n")

    def progress(self, step: int, text: str):
        if self.s0 is None:
            self.s0, self.t0 = step, time.time()
        if not self.tty:
            return
        done = step / max(self.total, 1)
        rate = (step - self.s0) / max(time.time() - self.t0, 1e-9)
        eta = (self.total - step) / rate if rate > 0 else float("inf")
        bar = "#" * int(30 * done)
        eta_s = f"{eta / 60:.0f} min" if math.isfinite(eta) else "?"
        sys.stderr.write(f"\r\033[K[{bar:<30}] {step}/{self.total} {rate:.2f} it/s "
                         f"eta {eta_s} {text}")
        sys.stderr.flush()


def checkpoint_config(path: str) -> dict:
    """The effective config stored in a trainer checkpoint, checked like a YAML config."""
    stored = torch.load(path, map_location="cpu").get("config")
    if not isinstance(stored, dict):
        raise ValueError(f"{path}: no 'config' in the checkpoint")
    return checked_config(stored, path)


def save_checkpoint(path: str, **state):
    tmp = path + ".tmp"
    torch.save(state, tmp)
    os.replace(tmp, path)


def compact_checkpoint(src: str, dst: str) -> int:
    """Writes `src` (a last.pt) to `dst` with Adam's moments in bfloat16, the committed
    resumable checkpoint's format: a third smaller, and a resume casts them back to the
    parameters' fp32 (the moments' relative rounding, 2^-9, is far below their step-to-step
    change). Returns the checkpoint's step."""
    ck = torch.load(src, map_location="cpu")
    for state in ck["optimizer"]["state"].values():
        for key in ("exp_avg", "exp_avg_sq"):
            if key in state:
                state[key] = state[key].to(torch.bfloat16)
    save_checkpoint(dst, **ck)
    return int(ck["step"])


def export_best(out: str, model, cfg: dict, step: int, metrics: dict):
    """Exports the model to out/best.safetensors with the provenance in its metadata."""
    from .export import export_model

    d = data_config(cfg)
    provenance = {
        "training_config": json.dumps(cfg, sort_keys=True),
        "train_home_seeds": f"[{d.train_seed_start}, {d.train_seed_start + d.train_homes})",
        "val_home_seeds": f"[{d.val_seed_start}, {d.val_seed_start + d.val_homes})",
        "steps": str(step),
        "validation": json.dumps(metrics, sort_keys=True),
    }
    export_model(model, os.path.join(out, "best.safetensors"), provenance=provenance,
                 query_normalization=d.query_normalization)


def save_config(out: str, cfg: dict) -> list:
    """Writes the run's effective config to out/config.yaml, so that the file always says what
    the run does (a resume may change train.steps, threads or milestones). Returns the changed
    keys as "section.key old -> new" (empty for a new run or an unchanged config)."""
    path = os.path.join(out, "config.yaml")
    old = None
    if os.path.exists(path):
        with open(path) as f:
            old = yaml.safe_load(f)
    text = yaml.safe_dump(cfg, sort_keys=False)
    new = yaml.safe_load(text)
    if old == new:
        return []
    with open(path, "w") as f:
        f.write(text)
    if old is None:
        return []
    changes = []
    for section, values in new.items():
        before = old.get(section)
        if isinstance(values, dict) and isinstance(before, dict):
            changes += [f"{section}.{k} {before.get(k)} -> {v}"
                        for k, v in values.items() if before.get(k) != v]
        elif before != values:
            changes.append(f"{section} {before} -> {values}")
    return changes


# --------------------------------------------------------------------------------------------
# Distributed training (torchrun): DistributedDataParallel, gloo on CPUs, NCCL on GPUs


@dataclasses.dataclass(frozen=True)
class Ranks:
    """This process's place in a torchrun launch; world 1 without one."""
    rank: int = 0
    world: int = 1
    local_rank: int = 0
    backend: str = ""

    @property
    def main(self) -> bool:
        """Rank 0 validates, logs and writes checkpoints."""
        return self.rank == 0


def init_distributed(device: str) -> Ranks:
    """Joins the process group torchrun describes (WORLD_SIZE, RANK, LOCAL_RANK, MASTER_ADDR,
    MASTER_PORT in the environment): NCCL for a CUDA device, gloo otherwise."""
    if int(os.environ.get("WORLD_SIZE", "1")) <= 1:
        return Ranks()
    import torch.distributed as dist

    backend = "nccl" if device.startswith("cuda") else "gloo"
    if not dist.is_initialized():
        dist.init_process_group(backend)
    return Ranks(dist.get_rank(), dist.get_world_size(),
                 int(os.environ.get("LOCAL_RANK", "0")), backend)


def from_rank0(ranks: Ranks, obj):
    """`obj` of rank 0 on every rank (e.g. the checkpoint only rank 0 reads)."""
    if ranks.world == 1:
        return obj
    import torch.distributed as dist

    box = [obj]
    dist.broadcast_object_list(box, src=0)
    return box[0]


def all_ranks(ranks: Ranks, flag: bool) -> bool:
    """True when `flag` holds on every rank (so that all of them skip a step together)."""
    if ranks.world == 1:
        return flag
    import torch.distributed as dist

    t = torch.tensor([int(flag)], dtype=torch.int64)
    dist.all_reduce(t, op=dist.ReduceOp.MIN)
    return bool(t.item())


def check_replicas(ranks: Ranks, model: torch.nn.Module, step: int):
    """Raises unless every rank holds bit-identical parameters (DDP's all-reduced gradients and
    one optimiser state keep them so); returns the parameters' checksum."""
    digest = hashlib.sha256()
    for p in model.parameters():
        digest.update(p.detach().cpu().float().numpy().tobytes())
    mine = int.from_bytes(digest.digest()[:7], "little")
    if ranks.world == 1:
        return mine
    import torch.distributed as dist

    sums = [torch.zeros(1, dtype=torch.int64) for _ in range(ranks.world)]
    dist.all_gather(sums, torch.tensor([mine], dtype=torch.int64))
    if len({int(t.item()) for t in sums}) != 1:
        raise RuntimeError(f"step {step}: the ranks' parameters differ "
                           f"({[f'{int(t.item()):014x}' for t in sums]})")
    return mine


def barrier(ranks: Ranks):
    if ranks.world > 1:
        import torch.distributed as dist

        dist.barrier()


# --------------------------------------------------------------------------------------------


def train(cfg: dict, out: str, resume: bool = False, init: str | None = None) -> dict:
    """Runs (or resumes) a training run; returns the best validation metrics. `init` starts a
    new run from an exported weight file (e.g. the shipped model) instead of random weights."""
    tc = cfg["train"]
    ranks = init_distributed(str(tc["device"]))
    if ranks.main:
        os.makedirs(out, exist_ok=True)
    torch.set_num_threads(int(tc["threads"]))
    torch.manual_seed(int(cfg["seed"]))
    dcfg = data_config(cfg)
    channels_last = bool(tc["channels_last"])
    device = training_device(str(tc["device"]))
    if ranks.world > 1 and device.type == "cuda":
        device = torch.device("cuda", ranks.local_rank)  # one GPU per rank
        torch.cuda.set_device(device)
    model = build_model(cfg["model"])
    if init:
        from .export import load_weights

        load_weights(init, model)  # the learned loss weights (not exported) start at 0
    model = model.to(device)  # before the optimiser is built over its parameters
    if channels_last:
        model = model.to(memory_format=torch.channels_last)
    model.train()
    query_size = int(model.config.query_size) if hasattr(model, "config") else 128
    criterion = model.gnn_loss  # the learned loss weights, optimised with the network
    opt = torch.optim.Adam(model.parameters(), lr=float(tc["lr"]))
    sched = torch.optim.lr_scheduler.MultiStepLR(opt, milestones(cfg), gamma=float(tc["gamma"]))
    steps = int(tc["steps"])
    step, best = 0, None
    last = os.path.join(out, "last.pt")
    log = Logger(out, steps, quiet=not ranks.main)
    if resume:
        if ranks.main and not os.path.exists(last):
            raise FileNotFoundError(f"--resume: {last} does not exist")
        # Rank 0 reads it and hands it on: the other ranks (other machines) need no copy.
        ck = from_rank0(ranks, torch.load(last, map_location="cpu") if ranks.main else None)
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        sched.load_state_dict(ck["scheduler"])
        step, best = int(ck["step"]), ck.get("best")
        # The schedule follows train.steps and train.lr, which a resume may change (--steps,
        # --milestone-steps, --lr).
        sched.milestones = collections.Counter(milestones(cfg))
        sched.base_lrs = [float(tc["lr"])] * len(opt.param_groups)
        for group, lr in zip(opt.param_groups, sched._get_closed_form_lr()):
            group["initial_lr"] = float(tc["lr"])
            group["lr"] = lr
        log.line(f"resumed from {last} at step {step} (best {best})")
        changes = save_config(out, cfg) if ranks.main else []
        if changes:
            log.line("config.yaml updated: " + ", ".join(changes))
    else:
        if ranks.main:
            save_config(out, cfg)
        log.line(f"config: {json.dumps(cfg)}" + (f" (initialised from {init})" if init else ""))
    log.line(f"world size {ranks.world}" + (
        f" ({ranks.backend}; {tc['batch_size']} queries per rank, "
        f"{int(tc['batch_size']) * ranks.world} per step)" if ranks.world > 1 else ""))
    # DistributedDataParallel all-reduces the gradients (the learned loss weights are
    # parameters of the model too) and keeps rank 0's BatchNorm statistics on every rank.
    net = model
    if ranks.world > 1:
        net = torch.nn.parallel.DistributedDataParallel(
            model, device_ids=[device.index] if device.type == "cuda" else None)

    batches = data_mod.OnlineBatches(dcfg, query_size, int(tc["batch_size"]), int(cfg["seed"]),
                                     augment=bool(tc["augment"]),
                                     photo_augment=bool(tc["photo_augment"]), rank=ranks.rank)
    val_homes = []
    if ranks.main:
        t_val = time.time()
        val_homes = cached_validation_set(os.path.join(out, "val_set.pt"), dcfg, query_size,
                                          int(cfg["seed"]))
        log.line(f"validation set: {len(val_homes)} homes, "
                 f"{sum(h.query.shape[0] for h in val_homes)} queries, "
                 f"{sum(len(h.grid_m) for h in val_homes)} grid panoramas "
                 f"({time.time() - t_val:.1f} s)")

    replicas_said = False  # the replica check is said once per launch in the log

    def checkpoint():
        nonlocal replicas_said
        checksum = check_replicas(ranks, model, step)
        if ranks.world > 1 and not replicas_said:
            log.line(f"step {step}: parameters identical on all {ranks.world} ranks "
                     f"(checksum {checksum:014x})")
            replicas_said = True
        if ranks.main:
            save_checkpoint(last, model=model.state_dict(), optimizer=opt.state_dict(),
                            scheduler=sched.state_dict(), step=step, best=best, config=cfg)

    negatives = float(tc["negative_weight"]) > 0 or float(tc["ranking_weight"]) > 0
    t_data = t_step = 0.0
    window = 0
    sums: dict = {}
    stream = batches.stream(step, prefetch=bool(tc["prefetch"]))
    while step < steps:
        t0 = time.time()
        _, b = next(stream)
        b = to_device(b, device)
        t1 = time.time()
        masked = mask_pairs(b["query"].shape[0], b["panos_per_query"],
                            int(tc["mask_pairs_per_query"]), step)
        out_b = forward_batch(net, b, channels_last, bool(tc["bf16"]), negatives, masked)
        terms = batch_losses(model, criterion, b, out_b, bool(tc["decoder_loss"]),
                             float(tc["ranking_temperature"]), masked)
        total = total_loss(criterion, terms, tc)
        opt.zero_grad(set_to_none=True)
        if all_ranks(ranks, bool(torch.isfinite(total))):
            total.backward()
            opt.step()
        else:  # keep the run alive: skip the update, keep the step count and schedule
            log.line(f"step {step + 1}: non-finite loss "
                     f"{ {k: float(v) for k, v in terms.items()} }, update skipped")
        sched.step()
        step += 1
        t2 = time.time()
        t_data += t1 - t0
        t_step += t2 - t1
        window += 1
        for name, v in terms.items():
            sums[name] = sums.get(name, 0.0) + float(v)
        sums["total"] = sums.get("total", 0.0) + float(total)
        log.progress(step, f"loss {float(total):.3f}")
        if step % int(tc["log_every"]) == 0 or step == steps:
            means = {k: v / window for k, v in sums.items()}
            entry = {"step": step, "lr": sched.get_last_lr()[0],
                     "data_s": t_data / window, "step_s": t_step / window, **means}
            log.record(entry)
            log.line(f"step {step}/{steps} " + " ".join(
                f"{k} {v:.4f}" for k, v in means.items()) +
                f" | lr {entry['lr']:.2e} data {entry['data_s']:.3f}s "
                f"train {entry['step_s']:.3f}s")
            t_data = t_step = 0.0
            window = 0
            sums = {}
        validating = step % int(tc["val_every"]) == 0 or step == steps
        if validating and not ranks.main:
            barrier(ranks)  # while rank 0 validates
            best = from_rank0(ranks, None)
            checkpoint()
        elif validating:
            t_v = time.time()
            metrics = validate(model, val_homes, channels_last)
            log.record({"step": step, "validation": metrics})
            improved = better(metrics, best)
            log.line(f"validation at step {step}: " + " ".join(
                f"{k} {v:.4g}" for k, v in metrics.items()) +
                f" ({time.time() - t_v:.1f} s){' (best)' if improved else ''}")
            if improved:
                best = dict(metrics, step=step)
                save_checkpoint(os.path.join(out, "best.pt"), model=model.state_dict(),
                                step=step, metrics=best, config=cfg)
                export_best(out, model, cfg, step, best)
            barrier(ranks)
            best = from_rank0(ranks, best)
            checkpoint()
        elif step % int(tc["ckpt_every"]) == 0:
            checkpoint()
    checkpoint()
    log.line(f"done: {step} steps, best {best}")
    return best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", required=True, help="training YAML (python/configs/*.yaml)")
    ap.add_argument("--out", required=True, help="run directory (checkpoints, logs, export)")
    ap.add_argument("--resume", action="store_true", help="continue from OUT/last.pt")
    ap.add_argument("--steps", type=int,
                    help="override train.steps (on --resume the LR milestones follow it)")
    ap.add_argument("--milestone-steps", type=int, nargs="+", metavar="S",
                    help="decay the lr at these steps (sets train.milestones to S / train.steps)")
    ap.add_argument("--lr", type=float, help="override train.lr (the rate before any decay)")
    ap.add_argument("--threads", type=int, help="override train.threads (torch intra-op threads)")
    ap.add_argument("--device", help="override train.device (cpu, cuda, cuda:N)")
    ap.add_argument("--init", help="start a new run from this exported .safetensors (not with --resume)")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override one config key (VALUE is YAML), e.g. "
                         "train.mask_pairs_per_query=2; repeatable")
    args = ap.parse_args(argv)
    if args.resume and os.path.exists(os.path.join(args.out, "config.yaml")):
        cfg = load_config(os.path.join(args.out, "config.yaml"))
    elif args.resume and os.path.exists(os.path.join(args.out, "last.pt")):
        # A committed checkpoint copied into a new run folder: it carries its run's config.
        cfg = checkpoint_config(os.path.join(args.out, "last.pt"))
    else:
        cfg = load_config(args.config)
    for item in args.set:
        key, sep, value = item.partition("=")
        section, dot, name = key.partition(".")
        if not sep or not dot or section not in ("data", "train"):
            ap.error(f"--set {item!r}: expected data.KEY=VALUE or train.KEY=VALUE")
        try:
            cfg = checked_config(_merge(cfg, {section: {name: yaml.safe_load(value)}}),
                                 f"--set {item}")
        except (ValueError, yaml.YAMLError) as e:
            ap.error(str(e))
    if args.steps is not None:
        cfg["train"]["steps"] = args.steps
    if args.milestone_steps is not None:
        steps, ms = int(cfg["train"]["steps"]), args.milestone_steps
        if any(not 0 < s <= steps for s in ms) or any(b <= a for a, b in zip(ms, ms[1:])):
            ap.error(f"--milestone-steps {ms}: need strictly increasing steps in [1, {steps}] "
                     "(train.steps)")
        cfg["train"]["milestones"] = [s / steps for s in ms]
    if args.lr is not None:
        if not args.lr > 0:
            ap.error(f"--lr {args.lr}: must be positive")
        cfg["train"]["lr"] = args.lr
    if args.threads is not None:
        cfg["train"]["threads"] = args.threads
    if args.device is not None:
        cfg["train"]["device"] = args.device
    try:
        training_device(str(cfg["train"]["device"]))
    except ValueError as e:
        ap.error(str(e))
    if args.init and args.resume:
        ap.error("--init starts a new run; --resume continues one: give one of them")
    train(cfg, args.out, resume=args.resume, init=args.init)


if __name__ == "__main__":
    main()
