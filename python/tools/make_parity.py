#!/usr/bin/env python3
"""Writes the parity data of docs/parity.md: seeded weights, fixed inputs and every stage output.

/usr/bin/python3 python/tools/make_parity.py --config {paper,resnet18,mini,mini-deep,mini-wide,mini-q256} --out DIR [--panos P]
writes DIR/<config>.safetensors (the state dict, float32, `num_batches_tracked` dropped, with the
architecture metadata) and DIR/<config>_io.safetensors (inputs and stage outputs, float32).
"""

import argparse
import os
import sys
import time

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from spvloc_train import safetensors_io  # noqa: E402
from spvloc_train.export import architecture_metadata  # noqa: E402
from spvloc_train.model import CONFIGS, build_model  # noqa: E402

SEED = 20240924
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


#: Target standard deviation of the re-randomised output convs' weight term (bias excluded), so that
#: probabilities, deltas and mask logits vary visibly around their biases.
OUTPUT_STD = {"classification": 1.5, "regression": 1.0, "seg_out": 2.0}


def _output_convs(model):
    bbd = model.bounding_box_decoder
    return {
        "classification": bbd.classification.output,
        "regression": bbd.regression.output,
        "seg_out": bbd.correlation_model.mask_decoder.seg_out,
    }


def randomise_for_parity(model: torch.nn.Module, gen: torch.Generator) -> None:
    """Non-trivial BN statistics and affine terms everywhere; random zero-initialised outputs."""
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                c = m.num_features
                m.running_mean.copy_(torch.randn(c, generator=gen) * 0.1)
                m.running_var.copy_(torch.rand(c, generator=gen) + 0.5)
                m.weight.copy_(torch.rand(c, generator=gen) + 0.5)
                m.bias.copy_(torch.randn(c, generator=gen) * 0.1)
        for conv in _output_convs(model).values():
            conv.weight.copy_(torch.randn(conv.weight.shape, generator=gen) * 0.02)


def calibrate_outputs(model, query, pano, fov) -> None:
    """Rescale the random output-conv weights so their weight term has OUTPUT_STD on these inputs.

    The term is linear in the weight, so one pass measures it exactly.
    """
    convs = _output_convs(model)
    measured = {}
    hooks = [
        conv.register_forward_hook(
            lambda m, _, out, name=name: measured.__setitem__(
                name, (out - m.bias.view(1, -1, 1, 1)).std().item()
            )
        )
        for name, conv in convs.items()
    ]
    run_stages(model, query, pano, fov)
    for h in hooks:
        h.remove()
    with torch.no_grad():
        for name, conv in convs.items():
            conv.weight.mul_(OUTPUT_STD[name] / measured[name])


def make_query(size: int, gen: torch.Generator) -> torch.Tensor:
    """A smooth random-ish RGB image in [0, 1], ImageNet-normalised, (1, 3, S, S)."""
    y, x = torch.meshgrid(torch.linspace(0, 1, size), torch.linspace(0, 1, size), indexing="ij")
    channels = []
    for _ in range(3):
        a = torch.rand(4, generator=gen)
        f = 1 + 6 * torch.rand(4, generator=gen)
        img = 0.5 + 0.2 * torch.sin(f[0] * 3 * x + 5 * a[0]) * torch.cos(f[1] * 3 * y + 5 * a[1])
        img = img + 0.15 * torch.sin(f[2] * 4 * (x + y) + 5 * a[2]) + 0.1 * (a[3] - 0.5) * x
        channels.append(img + 0.05 * torch.rand(size, size, generator=gen))
    img = torch.stack(channels).clamp(0, 1)
    mean = torch.tensor(IMAGENET_MEAN).view(3, 1, 1)
    std = torch.tensor(IMAGENET_STD).view(3, 1, 1)
    return ((img - mean) / std).unsqueeze(0)


def make_panos(count: int, gen: torch.Generator, h: int = 128, w: int = 256) -> torch.Tensor:
    """Blocky semantic panoramas: ceiling/wall/floor bands, doors, windows, void (P, 1, H, W)."""
    panos = torch.zeros(count, 1, h, w)
    for p in range(count):
        pano = torch.full((h, w), 3.0)
        cuts = sorted(torch.randint(0, w, (5,), generator=gen).tolist())
        bounds = [0] + cuts + [w]
        for c0, c1 in zip(bounds[:-1], bounds[1:]):
            top = int(torch.randint(30, 50, (1,), generator=gen))
            bottom = int(torch.randint(78, 100, (1,), generator=gen))
            pano[:top, c0:c1] = 2.0
            pano[bottom:, c0:c1] = 1.0
        for cls, (r0, r1) in ((4, (45, 95)), (5, (40, 70))):
            c0 = int(torch.randint(0, w - 40, (1,), generator=gen))
            pano[r0:r1, c0 : c0 + 10 + int(torch.randint(0, 30, (1,), generator=gen))] = float(cls)
        c0 = int(torch.randint(0, w - 20, (1,), generator=gen))
        pano[50:80, c0 : c0 + 16] = 0.0
        panos[p, 0] = pano
    return panos


def run_stages(model, query, pano, fov):
    """Every stage of docs/parity.md, batch dims kept."""
    with torch.no_grad():
        e, f, x1, x2 = model.encode_query(query)
        pano_feat = model.encode_pano(pano)
        corr = model.correlate(f, pano_feat)
        cls, reg = model.heads(corr["r_star_up"])
        pose_feat, pose_in, delta_t, log_q = model.pose(corr["r_star_up"], fov)
        out = dict(query=query, pano=pano, fov=fov, x1=x1, x2=x2, F=f, E=e)
        out["layout"] = model.layout(e)
        out["pano_feat"] = pano_feat
        out.update(corr)
        out.update(cls=cls, reg=reg, boxes=model.decode_boxes(reg), score=model.score(cls))
        out["mask"] = model.mask(corr["r_star"])
        out.update(pose_feat=pose_feat, pose_in=pose_in, delta_t=delta_t, log_q=log_q)
    return {k: v.contiguous().float() for k, v in out.items()}


def make_parity(config: str, out_dir: str, panos: int = 2, fov: float = 1.2):
    """Writes both files; returns (weights path, io path)."""
    torch.manual_seed(SEED)
    gen = torch.Generator().manual_seed(SEED)
    model = build_model(config)
    randomise_for_parity(model, gen)
    model.eval()
    query = make_query(model.config.query_size, gen)
    pano = make_panos(panos, gen, *model.config.pano_size)
    fov_t = torch.tensor([fov])
    calibrate_outputs(model, query, pano, fov_t)
    stages = run_stages(model, query, pano, fov_t)
    os.makedirs(out_dir, exist_ok=True)
    meta = architecture_metadata(model.config)
    state = {
        k: v.detach().float().contiguous()
        for k, v in model.state_dict().items()
        if not k.endswith("num_batches_tracked")
    }
    weights_path = os.path.join(out_dir, f"{config}.safetensors")
    io_path = os.path.join(out_dir, f"{config}_io.safetensors")
    safetensors_io.save_file(state, weights_path, meta)
    io_meta = dict(meta, panos=str(panos), seed=str(SEED), torch=torch.__version__)
    safetensors_io.save_file(stages, io_path, io_meta)
    return weights_path, io_path


def main(argv=None):
    parser = argparse.ArgumentParser(description="Write parity data (docs/parity.md).")
    parser.add_argument("--config", required=True, choices=sorted(CONFIGS))
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--panos", type=int, default=2, help="number of panoramas P")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    args = parser.parse_args(argv)
    if args.panos < 1:
        parser.error("--panos must be >= 1")
    torch.set_num_threads(args.threads)
    start = time.perf_counter()
    paths = make_parity(args.config, args.out, args.panos)
    print(f"{args.config}: wrote {paths[0]} and {paths[1]} in {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
