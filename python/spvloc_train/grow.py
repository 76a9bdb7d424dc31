"""Grow a training checkpoint into a deeper configuration without changing what it computes.

    PYTHONPATH=python /usr/bin/python3 -m spvloc_train.grow CHECKPOINT OUT.pt --config mini-deep \\
        [--weights FILE.safetensors]

Every tensor of the checkpoint's network (its network tensors replaced by --weights when given,
e.g. the shipped file) is copied into the target configuration. Each residual block the target
adds starts as the identity: its last BatchNorm has scale and shift zero, so the block adds
nothing to its skip connection, whose input is already rectified (Net2DeeperNet; the
zero-initialised residual of Goyal et al.). Adam's moments are carried over for every copied
parameter, the new parameters start without state (Adam initialises them at their first
step), and the scheduler, step and learned loss weights are kept, so a resumed run continues
the same optimisation with more capacity (models/README.md, the capacity lever).
"""

from __future__ import annotations

import argparse
import copy
import sys

import torch
from torch import nn
from torchvision.models.resnet import BasicBlock

from .export import is_training_only, load_weights
from .model import CONFIGS, build_model


def grow_state(source: nn.Module, target: nn.Module) -> None:
    """Copies source's state into target, a configuration with more residual blocks; the blocks
    without a counterpart become identities. Raises ValueError for any other difference."""
    src = source.state_dict()
    new_blocks = [name for name, m in target.named_modules()
                  if isinstance(m, BasicBlock) and f"{name}.conv1.weight" not in src]
    state = target.state_dict()
    for key, value in state.items():
        if key in src:
            if src[key].shape != value.shape:
                raise ValueError(f"tensor {key}: shape {tuple(src[key].shape)} in the source, "
                                 f"{tuple(value.shape)} in the target configuration")
            value.copy_(src[key])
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
    """Adam's state_dict for target's parameters: each copied parameter keeps its moments, the
    new ones have none."""
    src_index = {name: i for i, (name, _) in enumerate(source.named_parameters())}
    names = [name for name, _ in target.named_parameters()]
    out = copy.deepcopy(opt_state)
    if len(out["param_groups"]) != 1:
        raise ValueError("optimizer: expected one parameter group")
    out["param_groups"][0]["params"] = list(range(len(names)))
    out["state"] = {i: copy.deepcopy(opt_state["state"][src_index[n]])
                    for i, n in enumerate(names)
                    if n in src_index and src_index[n] in opt_state["state"]}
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
