"""Grow a training checkpoint into a larger configuration, keeping what it has learnt.

    PYTHONPATH=python /usr/bin/python3 -m spvloc_train.grow CHECKPOINT OUT.pt --config mini-wide \\
        [--weights FILE.safetensors]

Every tensor of the checkpoint's network (its network tensors replaced by --weights when given,
e.g. the shipped file) is copied into the target configuration, which may differ from the
source's in three ways only:
- deeper (more residual blocks per query stage, mini-deep): each added block starts as the
  identity: its last BatchNorm has scale and shift zero, so the block adds nothing to its skip
  connection, whose input is already rectified (Net2DeeperNet; the zero-initialised residual
  of Goyal et al.);
- wider correlation (more channels C in F, the panorama feature and the correlation,
  mini-wide): a widened tensor keeps its old entries in its leading slice, the added channels
  keep their fresh initialisation and compute from everything, and the weights from an added
  input channel into an old output channel start at zero, so every old channel computes what
  it did and nothing else reads the added ones (Net2WiderNet with zero fan-out);
- larger query (mini-q256): every query layer is convolutional and its features are resized to
  the correlation's 7×7, so every tensor is copied unchanged. This one growth does change what
  the network computes: it sees the photo at twice the scale (an 8×8 stride-32 feature instead
  of 4×4), and the first steps of the resumed run adapt it (FixRes-style fine-tuning).
The first two compute exactly what the source did (python/tests/test_grow.py).
Adam's moments are carried over for every copied parameter (zero for a widened tensor's added
entries), the new parameters start without state (Adam initialises them at their first step),
and the scheduler, step and learned loss weights are kept, so a resumed run continues the same
optimisation with more capacity (models/README.md, the capacity levers).
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import sys

import torch
from torch import nn
from torchvision.models.resnet import BasicBlock

from .export import is_training_only, load_weights
from .model import CONFIGS, ModelConfig, build_model

#: The configuration fields a growth may increase (the others must be equal).
GROWABLE = ("resnet_blocks", "correlation_dim", "query_size")


def _as_tuple(value) -> tuple:
    return value if isinstance(value, tuple) else (value,)


def check_growth(source: ModelConfig, target: ModelConfig) -> None:
    """Raises ValueError unless target is source with more residual blocks per query stage,
    a wider correlation and/or a larger query."""
    for field in dataclasses.fields(ModelConfig):
        a, b = getattr(source, field.name), getattr(target, field.name)
        if field.name == "name" or a == b:
            continue
        grows = field.name in GROWABLE and all(
            y >= x for x, y in zip(_as_tuple(a), _as_tuple(b)))
        if not grows:
            raise ValueError(f"configuration {target.name!r} is not a growth of {source.name!r}: "
                             f"{field.name} {a} -> {b} (a growth adds residual blocks, "
                             "correlation channels or query pixels only)")


def _widened(old: torch.Tensor, fresh: torch.Tensor, key: str) -> torch.Tensor:
    """fresh with old in its leading slice; a weight's added-input -> old-output block zero."""
    if old.dim() != fresh.dim() or any(o > n for o, n in zip(old.shape, fresh.shape)):
        raise ValueError(f"tensor {key}: shape {tuple(old.shape)} in the source, "
                         f"{tuple(fresh.shape)} in the target configuration")
    out = fresh.clone()
    out[tuple(slice(0, n) for n in old.shape)] = old
    if old.dim() >= 2:
        out[: old.shape[0], old.shape[1]:] = 0
    return out


def grow_state(source: nn.Module, target: nn.Module) -> None:
    """Copies source's state into target, a growth of its configuration (check_growth): blocks
    without a counterpart become identities, widened tensors keep the old channels' function."""
    check_growth(source.config, target.config)
    src = source.state_dict()
    new_blocks = [name for name, m in target.named_modules()
                  if isinstance(m, BasicBlock) and f"{name}.conv1.weight" not in src]
    state = target.state_dict()
    for key, value in state.items():
        if key in src:
            value.copy_(src[key] if src[key].shape == value.shape
                        else _widened(src[key], value, key))
        elif not any(key.startswith(block + ".") for block in new_blocks):
            raise ValueError(f"tensor {key} of the target has no source and is in no new "
                             "residual block: not a growth of the source configuration")
    extra = sorted(set(src) - set(state))
    if extra:
        raise ValueError(f"the target configuration lacks the source's tensor {extra[0]}")
    with torch.no_grad():
        for block in new_blocks:
            bn2 = target.get_submodule(block).bn2
            bn2.weight.zero_()
            bn2.bias.zero_()


def grow_optimizer(opt_state: dict, source: nn.Module, target: nn.Module) -> dict:
    """Adam's state_dict for target's parameters: each copied parameter keeps its moments (a
    widened one zero-padded), the new ones have none."""
    src_index = {name: i for i, (name, _) in enumerate(source.named_parameters())}
    params = list(target.named_parameters())
    out = copy.deepcopy(opt_state)
    if len(out["param_groups"]) != 1:
        raise ValueError("optimizer: expected one parameter group")
    out["param_groups"][0]["params"] = list(range(len(params)))
    out["state"] = {}
    for i, (name, param) in enumerate(params):
        if name not in src_index or src_index[name] not in opt_state["state"]:
            continue
        moments = copy.deepcopy(opt_state["state"][src_index[name]])
        for key in ("exp_avg", "exp_avg_sq"):
            if moments[key].shape != param.shape:
                padded = torch.zeros(param.shape, dtype=moments[key].dtype)
                padded[tuple(slice(0, n) for n in moments[key].shape)] = moments[key]
                moments[key] = padded
        out["state"][i] = moments
    return out


def grow_checkpoint(checkpoint: dict, config: str, weights: str | None = None) -> dict:
    """A trainer checkpoint (train.py's last.pt) grown into `config`."""
    cfg = copy.deepcopy(checkpoint["config"])
    source = build_model(cfg["model"])
    source.load_state_dict(checkpoint["model"])
    if weights:
        trained_loss = {k: v.clone() for k, v in source.state_dict().items() if is_training_only(k)}
        load_weights(weights, source)
        source.load_state_dict(trained_loss, strict=False)  # the file has no loss weights
    target = build_model(config)
    grow_state(source, target)
    cfg["model"] = config
    return dict(checkpoint, model=target.state_dict(), config=cfg,
                optimizer=grow_optimizer(checkpoint["optimizer"], source, target))


def _main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", help="trainer checkpoint (last.pt or a committed resume file)")
    parser.add_argument("out", help="grown checkpoint to write")
    parser.add_argument("--config", required=True, choices=sorted(CONFIGS))
    parser.add_argument("--weights", help="exported .safetensors whose network replaces the "
                                          "checkpoint's (the optimizer state is kept)")
    args = parser.parse_args(argv)
    try:
        grown = grow_checkpoint(torch.load(args.checkpoint, map_location="cpu"), args.config,
                                args.weights)
    except (OSError, KeyError, ValueError, RuntimeError) as e:
        sys.exit(f"error: {e}")
    torch.save(grown, args.out)


if __name__ == "__main__":
    _main()
