#!/usr/bin/env python3
"""PyTorch side of benchmarks/compare_torch.sh: times the same network stages as
spvloc_bench_nn (same weights, same inputs, same thread count) in eager mode and as frozen
TorchScript (torch.jit.freeze(torch.jit.trace(...)) + optimize_for_inference), then prints both
runtimes side by side with ratios and GFLOP/s.

/usr/bin/python3 benchmarks/compare_torch.py --config C --dir PARITY_DIR --ours FILE
    [--panos 40] [--reps 5] [--threads 2]
FILE holds spvloc_bench_nn's `name ms` lines. Returns the totals (query + P pairs + pose on 3).
"""

import argparse
import os
import statistics
import sys
import time

import torch
import torch.nn.functional as F
from torch import nn

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
from spvloc_train import safetensors_io  # noqa: E402
from spvloc_train.model import build_model  # noqa: E402

PEAK_GFLOPS = 410.0  # 2 Zen 5 cores, FP32 (machine-baselines.md)


class QueryEncoder(nn.Module):
    """encode_query + f_conv1/f_conv2 + global average: (F, F̂, F̃), as SpvlocNetwork does."""

    def __init__(self, m):
        super().__init__()
        self.q = m.query_embedder
        self.cm = m.bounding_box_decoder.correlation_model

    def forward(self, img):
        x1 = self.q.layers_1(img)
        x2 = self.q.layers(x1)
        f = torch.cat([F.interpolate(x2, size=(7, 7), mode="bilinear", align_corners=False),
                       F.interpolate(x1, size=(7, 7), mode="bilinear", align_corners=False)], 1)
        if self.q.dim_adaption is not None:
            f = self.q.dim_adaption(f)
        return f, self.cm.f_conv2(self.cm.f_conv1(f)), f.mean(dim=(2, 3), keepdim=True)


class Scorer(nn.Module):
    """Scores P cached pano features against one query: correlation (groups = C, shared
    kernel), r1/r2/r3, R*, 1.2x resize, classification head, max over anchors."""

    def __init__(self, m):
        super().__init__()
        self.cm = m.bounding_box_decoder.correlation_model
        self.cls = m.bounding_box_decoder.classification

    def r_star_up(self, f_hat, f_tilde, feats):
        c = feats.shape[1]
        corr = F.conv2d(feats, f_hat.reshape(c, 1, 3, 3), padding=1, groups=c)
        r = torch.cat([self.cm.r2_conv(feats * f_tilde), self.cm.r3_conv(feats - f_tilde),
                       self.cm.r1_conv(corr)], 1)
        return F.interpolate(self.cm.r_star_conv(r), size=(8, 18), mode="bilinear",
                             align_corners=False)

    def forward(self, f_hat, f_tilde, feats):
        return self.cls(self.r_star_up(f_hat, f_tilde, feats))[..., 1].max(dim=-1).values


class Pose(nn.Module):
    """Correlation of the selected pairs + pano_bb_compress + FoV scaling + pose MLP."""

    def __init__(self, m):
        super().__init__()
        self.scorer = Scorer(m)
        self.compress = m.pano_bb_compress
        self.mlp = m.pose_estimator_mlp

    def forward(self, f_hat, f_tilde, feats, fov):
        v = self.compress(self.scorer.r_star_up(f_hat, f_tilde, feats))
        return self.mlp(F.normalize(v, p=2, dim=-1) * fov)


def count_flops(module, *args):
    """2 x multiply-accumulates of every Conv2d and Linear (and the functional depthwise
    correlation), counted with forward hooks on one eager run."""
    total = [0]

    def conv_hook(m, inp, out):
        total[0] += out.numel() * (m.in_channels // m.groups) * m.kernel_size[0] * m.kernel_size[1]

    def lin_hook(m, inp, out):
        total[0] += out.numel() * m.in_features

    hooks = []
    for sub in module.modules():
        if isinstance(sub, nn.Conv2d):
            hooks.append(sub.register_forward_hook(conv_hook))
        elif isinstance(sub, nn.Linear):
            hooks.append(sub.register_forward_hook(lin_hook))
    with torch.no_grad():
        module(*args)
    for h in hooks:
        h.remove()
    if isinstance(module, (Scorer, Pose)):
        feats = args[2]
        total[0] += feats.numel() * 9  # depth-wise 3x3 correlation
    return 2 * total[0]


def median_ms(fn, reps):
    fn()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t) * 1e3)
    return statistics.median(times)


def frozen(module, args):
    with torch.no_grad():
        traced = torch.jit.trace(module, args, check_trace=False)
        return torch.jit.optimize_for_inference(torch.jit.freeze(traced.eval()))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--config", required=True)
    p.add_argument("--dir", required=True)
    p.add_argument("--ours", required=True)
    p.add_argument("--panos", type=int, default=40)
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--threads", type=int, default=2)
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    model = build_model(a.config)
    state = safetensors_io.load_file(os.path.join(a.dir, f"{a.config}.safetensors"))
    model.load_state_dict(state, strict=False)
    model.eval()
    io = safetensors_io.load_file(os.path.join(a.dir, f"{a.config}_io.safetensors"))
    query, pano = io["query"], io["pano"][:1].contiguous()
    ours = {}
    with open(a.ours) as f:
        for line in f:
            k, v = line.split()
            ours[k] = float(v)

    qenc, penc, scorer, pose = QueryEncoder(model).eval(), model.panorama_embedder, Scorer(model).eval(), Pose(model).eval()
    with torch.no_grad():
        _, f_hat, f_tilde = qenc(query)
        feat1 = penc(pano)
    feats = feat1.expand(a.panos, -1, -1, -1).contiguous()
    fov = torch.tensor([1.2])
    stages = {
        "query": (qenc, (query,), a.reps),
        "pano": (penc, (pano,), a.reps),
        "pair": (scorer, (f_hat, f_tilde, feat1), a.reps),
        "pairs": (scorer, (f_hat, f_tilde, feats), max(1, a.reps // 2)),
        "pose3": (pose, (f_hat, f_tilde, feats[:3].contiguous(), fov), a.reps),
    }
    rows = {}
    for name, (mod, args, reps) in stages.items():
        flops = count_flops(mod, *args)
        with torch.no_grad():
            eager = median_ms(lambda: mod(*args), reps)
            jit = frozen(mod, args)
            jit(*args)
            script = median_ms(lambda: jit(*args), reps)
        rows[name] = (flops, ours[f"{name}_ms"], eager, script)

    print(f"config {a.config}, {a.threads} threads, {a.panos} cached panoramas, torch {torch.__version__}")
    print(f"{'stage':<8}{'GFLOP':>8}{'ours ms':>10}{'eager ms':>10}{'jit ms':>10}"
          f"{'ours/eager':>12}{'ours/jit':>10}{'ours GF/s':>11}{'jit GF/s':>10}")
    for name, (flops, o, e, s) in rows.items():
        g = flops / 1e9
        print(f"{name:<8}{g:8.2f}{o:10.1f}{e:10.1f}{s:10.1f}{o / e:12.2f}{o / s:10.2f}"
              f"{g / o * 1e3:11.1f}{g / s * 1e3:10.1f}")
    tot = {k: rows["query"][i] + rows["pairs"][i] + rows["pose3"][i] for i, k in enumerate(("f", "o", "e", "s"))}
    print(f"{'total':<8}{tot['f'] / 1e9:8.2f}{tot['o']:10.1f}{tot['e']:10.1f}{tot['s']:10.1f}"
          f"{tot['o'] / tot['e']:12.2f}{tot['o'] / tot['s']:10.2f}"
          f"{tot['f'] / 1e9 / tot['o'] * 1e3:11.1f}{tot['f'] / 1e9 / tot['s'] * 1e3:10.1f}")
    print(f"(total = query + {a.panos} cached pairs + pose on 3; GFLOP and GF/s count direct "
          f"convolutions, so ours can pass the ~{PEAK_GFLOPS:.0f} GFLOP/s fp32 peak where its "
          f"Winograd layers multiply less: {100 * tot['f'] / 1e9 / tot['o'] * 1e3 / PEAK_GFLOPS:.0f} %)")
    return tot["o"] / tot["s"]


if __name__ == "__main__":
    r = main()
    if "--config" in sys.argv and sys.argv[sys.argv.index("--config") + 1] == "paper":
        with open(os.environ.get("SPVLOC_RATIO_FILE", os.devnull), "w") as f:
            f.write(f"{r:.4f}\n")
