"""Model <-> safetensors weight files with the architecture metadata of docs/networks.md.

A weight file holds the inference state dict (reference key names, BN running stats included;
the training-only `gnn_loss.*` and `num_batches_tracked` entries dropped) and `__metadata__`
{"architecture", "query_size", "pano_size", "classes", "format_version"} plus free-form
provenance strings. Loading a file into a different configuration raises.

CLI: /usr/bin/python3 -m spvloc_train.export [--config mini] STATE.pt OUT.safetensors
(STATE.pt: a torch.save'd state dict, or a dict holding one under "state_dict" or "model";
--config defaults to the model of a trainer checkpoint's config).
"""

from __future__ import annotations

import argparse
import sys
from typing import Dict, Mapping, Optional

import torch
from torch import nn

from . import safetensors_io
from .data import QUERY_NORMALIZATIONS
from .model import CONFIGS, ModelConfig, build_model, get_config

FORMAT_VERSION = "1"
#: Storage types a weight file may use.
WEIGHT_DTYPES = {"f32": torch.float32, "f16": torch.float16, "bf16": torch.bfloat16}


def is_training_only(key: str) -> bool:
    """Entries that inference never reads: the learned loss weights and BN batch counters."""
    return key.startswith("gnn_loss.") or key.endswith("num_batches_tracked")


def architecture_metadata(cfg: ModelConfig) -> Dict[str, str]:
    """The metadata keys every weight file carries for its configuration."""
    return {
        "architecture": cfg.name,
        "query_size": str(cfg.query_size),
        "pano_size": f"{cfg.pano_size[0]}x{cfg.pano_size[1]}",
        "classes": str(cfg.classes),
        "format_version": FORMAT_VERSION,
    }


def inference_state_dict(state: Mapping[str, torch.Tensor], dtype=torch.float32):
    """The state dict without training-only entries, floating tensors cast to dtype."""
    return {
        k: (v.detach().to(dtype) if v.is_floating_point() else v.detach()).contiguous()
        for k, v in state.items()
        if not is_training_only(k)
    }


def export_model(
    model: nn.Module,
    path: str,
    dtype: torch.dtype = torch.float32,
    provenance: Optional[Mapping[str, str]] = None,
    query_normalization: str = "imagenet",
) -> None:
    """Write model's inference weights and metadata (provenance cannot override the arch keys).
    `query_normalization` says how the runtime must normalise queries (data.normalise_query)."""
    if query_normalization not in QUERY_NORMALIZATIONS:
        raise ValueError(f"query_normalization {query_normalization!r}: expected one of "
                         f"{', '.join(QUERY_NORMALIZATIONS)}")
    meta = dict(provenance or {})
    meta.update(architecture_metadata(model.config))
    meta["query_normalization"] = query_normalization
    safetensors_io.save_file(inference_state_dict(model.state_dict(), dtype), path, meta)


def check_metadata(meta: Mapping[str, str], cfg: ModelConfig, path: str) -> None:
    """Raise ValueError when a file's architecture metadata does not describe cfg."""
    expected = architecture_metadata(cfg)
    for key, value in expected.items():
        if meta.get(key) != value:
            raise ValueError(
                f"{path}: metadata {key!r} is {meta.get(key)!r}, but config {cfg.name!r} "
                f"needs {value!r}"
            )


def load_state_into(model: nn.Module, state: Mapping[str, torch.Tensor], source: str) -> None:
    """Strict load that tolerates only missing training-only entries; names the bad keys."""
    own = model.state_dict()
    unexpected = sorted(set(state) - set(own))
    missing = sorted(k for k in set(own) - set(state) if not is_training_only(k))
    wrong = sorted(k for k in set(state) & set(own) if tuple(state[k].shape) != tuple(own[k].shape))
    if unexpected or missing or wrong:
        parts = []
        if missing:
            parts.append(f"missing {missing[:5]}{'...' if len(missing) > 5 else ''}")
        if unexpected:
            parts.append(f"unexpected {unexpected[:5]}{'...' if len(unexpected) > 5 else ''}")
        if wrong:
            k = wrong[0]
            parts.append(f"shape of {k}: {tuple(state[k].shape)} vs {tuple(own[k].shape)}")
        raise ValueError(f"{source}: does not match the model ({'; '.join(parts)})")
    model.load_state_dict({k: v.to(own[k].dtype) for k, v in state.items()}, strict=False)


def load_weights(path: str, model: Optional[nn.Module] = None) -> nn.Module:
    """Load a weight file into model (built from the file's architecture when None)."""
    tensors, meta = safetensors_io.load(path)
    if model is None:
        if "architecture" not in meta:
            raise ValueError(f"{path}: no 'architecture' in the metadata")
        model = build_model(get_config(meta["architecture"]).name)
    check_metadata(meta, model.config, path)
    load_state_into(model, tensors, path)
    return model


def _main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("state", help="torch.save'd state dict (or dict with 'state_dict')")
    parser.add_argument("out", help="output .safetensors")
    parser.add_argument("--config", choices=sorted(CONFIGS),
                        help="the network's configuration (default: a trainer checkpoint's model)")
    parser.add_argument("--dtype", default="f32", choices=sorted(WEIGHT_DTYPES))
    parser.add_argument("--query-normalization", choices=QUERY_NORMALIZATIONS,
                        help="how the weights expect queries normalised (default: the training "
                             "checkpoint's data.query_normalization, else imagenet)")
    args = parser.parse_args(argv)
    try:
        blob = torch.load(args.state, map_location="cpu")
        run_config = blob.get("config") if isinstance(blob, dict) else None
        normalization = args.query_normalization or (run_config or {}).get("data", {}).get(
            "query_normalization", "imagenet")
        for key in ("state_dict", "model"):
            if isinstance(blob, dict) and isinstance(blob.get(key), dict):
                blob = blob[key]
        config = args.config or (run_config or {}).get("model")
        if config is None:
            raise ValueError(f"{args.state}: no trainer config in the file; give --config")
        model = build_model(config)
        load_state_into(model, blob, args.state)
        export_model(model, args.out, WEIGHT_DTYPES[args.dtype], {"source": args.state},
                     normalization)
    except (ValueError, OSError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
    print(f"wrote {args.out} ({config}, {args.dtype}, {normalization} query normalisation)")


if __name__ == "__main__":
    _main()
