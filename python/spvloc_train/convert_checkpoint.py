"""Convert the authors' Lightning checkpoint (.ckpt) to a spvloc safetensors weight file.

/usr/bin/python3 -m spvloc_train.convert_checkpoint CKPT OUT.safetensors [--dtype f32|f16|bf16]

The checkpoint is a torch zip holding "state_dict" (reference key names, no prefix) and
"hyper_parameters" -> "config", a pickled yacs CfgNode (official header, correction 4).

A checkpoint is a pickle from the internet, and unpickling can run any code it names. So it is
never given to torch.load or to a plain Unpickler: the zip's data.pkl is read by an unpickler
whose globals come from an allow-list only (tensor and parameter rebuilds, storage types as
dtype markers, OrderedDict, set and frozenset, dict stand-ins for yacs' CfgNode and Lightning's
AttributeDict); any other global is refused with its name, before anything is called. Storages
are read from the zip records. Training-only entries (gnn_loss.*, num_batches_tracked) are
dropped. The architecture is recognised from the tensor names and shapes, cross-checked against
the pickled config, and written to the metadata together with provenance (source file, epoch,
step, config JSON).
"""

from __future__ import annotations

import _compat_pickle
import argparse
import collections
import io
import json
import os
import pickle
import sys
import types
import zipfile
from typing import Dict, Mapping, Optional, Tuple

import torch

from . import safetensors_io
from .export import WEIGHT_DTYPES, architecture_metadata, inference_state_dict, is_training_only
from .model import CONFIGS, build_model

#: The reference's IMAGE_BACKBONE values and our configurations.
BACKBONE_TO_ARCHITECTURE = {"efficient_s": "paper", "resnet18": "resnet18"}


class CfgNode(dict):
    """Stand-in for yacs.config.CfgNode: a dict whose pickled attributes land in __dict__."""

    def __getattr__(self, name):
        if name.startswith("__") or name not in self:
            raise AttributeError(name)
        return self[name]


class AttributeDict(CfgNode):
    """Stand-in for Lightning's AttributeDict (the pickled hparams container): a plain dict."""


def _rebuild_tensor(storage, offset, size, stride, requires_grad=False, *_):
    """torch._utils._rebuild_tensor_v2 on a flat tensor standing for the storage."""
    t = storage.as_strided(tuple(size), tuple(stride), offset)
    t.requires_grad_(requires_grad)
    return t


def _rebuild_parameter(data, requires_grad, *_):
    """torch._utils._rebuild_parameter (backward hooks, if any, are dropped)."""
    return torch.nn.Parameter(data, requires_grad)


#: torch.<Name>Storage -> dtype. A storage type only tells the dtype of a zip record.
_STORAGE_DTYPES = {
    "FloatStorage": torch.float32, "DoubleStorage": torch.float64, "HalfStorage": torch.float16,
    "BFloat16Storage": torch.bfloat16, "LongStorage": torch.int64, "IntStorage": torch.int32,
    "ShortStorage": torch.int16, "CharStorage": torch.int8, "ByteStorage": torch.uint8,
    "BoolStorage": torch.bool,
}  # fmt: skip

#: (module, name) -> what the unpickler hands out for it; every other global is refused.
ALLOWED_GLOBALS = {
    ("torch._utils", "_rebuild_tensor_v2"): _rebuild_tensor,
    ("torch._utils", "_rebuild_parameter"): _rebuild_parameter,
    ("collections", "OrderedDict"): collections.OrderedDict,
    ("builtins", "set"): set,
    ("builtins", "frozenset"): frozenset,
    ("yacs.config", "CfgNode"): CfgNode,
    ("pytorch_lightning.utilities.parsing", "AttributeDict"): AttributeDict,
    ("lightning_fabric.utilities.data", "AttributeDict"): AttributeDict,
    ("lightning.fabric.utilities.data", "AttributeDict"): AttributeDict,
    **{("torch", name): types.SimpleNamespace(dtype=dtype)
       for name, dtype in _STORAGE_DTYPES.items()},
}


class _RestrictedUnpickler(pickle.Unpickler):
    """Unpickles a torch zip's data.pkl: globals from ALLOWED_GLOBALS only, storages from the zip
    records."""

    def __init__(self, data, archive: zipfile.ZipFile, prefix: str, source: str):
        super().__init__(data)
        self.archive, self.prefix, self.source = archive, prefix, source
        self.storages: Dict[str, torch.Tensor] = {}

    def find_class(self, module, name):
        # Protocol-2 pickles (torch.save's) spell some modules the Python 2 way (__builtin__).
        module, name = _compat_pickle.NAME_MAPPING.get((module, name), (module, name))
        module = _compat_pickle.IMPORT_MAPPING.get(module, module)
        found = ALLOWED_GLOBALS.get((module, name))
        if found is None:
            raise pickle.UnpicklingError(
                f"{self.source}: refusing the pickled global {module}.{name}: a checkpoint may "
                "only name tensor rebuilds, storages, OrderedDict, set, frozenset, CfgNode and "
                "AttributeDict (anything else could run code)")
        return found

    def persistent_load(self, saved_id):
        if not (isinstance(saved_id, tuple) and len(saved_id) == 5 and saved_id[0] == "storage"):
            raise pickle.UnpicklingError(f"{self.source}: unsupported persistent id {saved_id!r}")
        _, storage_type, key, _location, numel = saved_id
        dtype = getattr(storage_type, "dtype", None)
        if not isinstance(dtype, torch.dtype) or not isinstance(key, str) or \
                not isinstance(numel, int):
            raise pickle.UnpicklingError(f"{self.source}: malformed storage record {saved_id!r}")
        if key not in self.storages:
            raw = bytearray(self.archive.read(f"{self.prefix}/data/{key}"))
            flat = torch.frombuffer(raw, dtype=dtype) if raw else torch.empty(0, dtype=dtype)
            if numel > flat.numel():
                raise pickle.UnpicklingError(f"{self.source}: storage {key} holds "
                                             f"{flat.numel()} elements, the pickle says {numel}")
            self.storages[key] = flat[:numel]
        return self.storages[key]


def read_torch_zip(path: str) -> object:
    """Loads a torch.save zip with the restricted unpickler (nothing it names is imported or
    run unless it is on ALLOWED_GLOBALS). Storages are read from the zip records (little-endian,
    CPU). Raises ValueError naming the file and the refused global or the defect."""
    try:
        with zipfile.ZipFile(path) as archive:
            pkl = [n for n in archive.namelist() if n.endswith("/data.pkl")]
            if len(pkl) != 1:
                raise ValueError(f"{path}: not a torch zip checkpoint (no single data.pkl)")
            prefix = pkl[0][: -len("/data.pkl")]
            return _RestrictedUnpickler(io.BytesIO(archive.read(pkl[0])), archive, prefix,
                                        path).load()
    except zipfile.BadZipFile:
        raise ValueError(f"{path}: not a torch zip checkpoint") from None
    except (pickle.UnpicklingError, KeyError, EOFError, TypeError, RuntimeError) as e:
        raise ValueError(f"{path}: cannot unpickle the checkpoint ({e})") from None


def load_checkpoint(path: str) -> dict:
    """A Lightning checkpoint on the CPU, read with the restricted unpickler (read_torch_zip)."""
    ckpt = read_torch_zip(path)
    if not isinstance(ckpt, dict) or not isinstance(ckpt.get("state_dict"), dict):
        raise ValueError(f"{path}: not a Lightning checkpoint (no 'state_dict' dictionary)")
    return ckpt


def to_plain(node):
    """A CfgNode tree as JSON-compatible plain values (tuples become lists)."""
    if isinstance(node, dict):
        return {str(k): to_plain(v) for k, v in node.items()}
    if isinstance(node, (list, tuple)):
        return [to_plain(v) for v in node]
    if isinstance(node, (str, int, float, bool)) or node is None:
        return node
    return repr(node)


def find_key(tree, key: str):
    """The value of the first `key` in a nested dict (depth-first), or None."""
    if isinstance(tree, dict):
        if key in tree:
            return tree[key]
        for v in tree.values():
            found = find_key(v, key)
            if found is not None:
                return found
    return None


def _fingerprint(cfg) -> Dict[str, tuple]:
    """Two tensors that tell the configurations apart without building them: stem and c1."""
    if cfg.query_backbone == "efficientnet_v2_s":
        stem = {"query_embedder.layers_1.0.0.weight": (24, 3, 3, 3)}
    else:
        stem = {"query_embedder.layers_1.0.weight": (cfg.resnet_widths[0], 3, 7, 7)}
    stem["panorama_embedder.c1.weight"] = (cfg.correlation_dim, cfg.pano_channels, 1, 1)
    return stem


def detect_architecture(state: Mapping[str, torch.Tensor], source: str) -> str:
    """The configuration whose inference keys and shapes the state dict matches exactly."""
    keys = {k: tuple(v.shape) for k, v in state.items() if not is_training_only(k)}

    def plausible(name):
        return all(keys.get(k) == v for k, v in _fingerprint(CONFIGS[name]).items())

    closest = None
    for name in sorted(CONFIGS, key=lambda n: not plausible(n)):  # likely ones first
        expected = {
            k: tuple(v.shape)
            for k, v in build_model(name).state_dict().items()
            if not is_training_only(k)
        }
        if expected == keys:
            return name
        diff = set(expected.items()) ^ set(keys.items())
        if closest is None or len(diff) < closest[1]:
            closest = (name, len(diff), sorted(diff)[:3])
    name, count, sample = closest
    raise ValueError(
        f"{source}: the state dict matches no configuration; closest is {name!r} with "
        f"{count} differing (key, shape) entries, e.g. {sample}"
    )


def convert(path: str, out: str, dtype: torch.dtype = torch.float32) -> Dict[str, str]:
    """Convert checkpoint `path` to `out`; returns the metadata written."""
    ckpt = load_checkpoint(path)
    state = ckpt["state_dict"]
    arch = detect_architecture(state, path)
    config = (ckpt.get("hyper_parameters") or {}).get("config")
    plain: Optional[dict] = to_plain(config) if config is not None else None
    if plain is not None:
        backbone = find_key(plain, "IMAGE_BACKBONE")
        if backbone is not None and BACKBONE_TO_ARCHITECTURE.get(backbone) != arch:
            raise ValueError(
                f"{path}: config IMAGE_BACKBONE={backbone!r} contradicts the weights ({arch!r})"
            )
        pano_size = find_key(plain.get("RENDER", {}), "PANO_SIZE")
        expected = list(CONFIGS[arch].pano_size)
        if pano_size is not None and list(pano_size) != expected:
            raise ValueError(f"{path}: RENDER.PANO_SIZE={pano_size} is not {expected}")
    meta = {"source": os.path.basename(path), "converted_by": "spvloc_train.convert_checkpoint"}
    for key in ("epoch", "global_step", "pytorch-lightning_version"):
        if key in ckpt:
            meta[f"source_{key.replace('-', '_')}"] = str(ckpt[key])
    if plain is not None:
        meta["source_config"] = json.dumps(plain, sort_keys=True)
        img_size = find_key(plain.get("INPUT", {}), "IMG_SIZE")
        if img_size is not None:
            meta["source_input_img_size"] = "x".join(str(s) for s in img_size)
    meta.update(architecture_metadata(CONFIGS[arch]))
    safetensors_io.save_file(inference_state_dict(state, dtype), out, meta)
    return meta


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description="Convert an SPVLoc .ckpt to safetensors.")
    parser.add_argument("ckpt")
    parser.add_argument("out")
    parser.add_argument("--dtype", default="f32", choices=sorted(WEIGHT_DTYPES))
    args = parser.parse_args(argv)
    try:
        meta = convert(args.ckpt, args.out, WEIGHT_DTYPES[args.dtype])
    except (ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
    print(f"wrote {args.out}: architecture {meta['architecture']}, {args.dtype}")


if __name__ == "__main__":
    main()
