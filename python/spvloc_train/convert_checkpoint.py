"""Convert the authors' Lightning checkpoint (.ckpt) to a spvloc safetensors weight file.

/usr/bin/python3 -m spvloc_train.convert_checkpoint CKPT OUT.safetensors [--dtype f32|f16|bf16]

The checkpoint is a torch zip holding "state_dict" (reference key names, no prefix) and
"hyper_parameters" -> "config", a pickled yacs CfgNode. yacs is not needed: while unpickling,
a stand-in `yacs.config.CfgNode` (a dict subclass) is placed in sys.modules when the real module
is missing (official header, correction 4), and the file is loaded with map_location="cpu".
Should other pickled classes be unimportable, the zip's records are read directly and those
classes replaced by dict stand-ins. Training-only entries (gnn_loss.*, num_batches_tracked) are dropped. The architecture is
recognised from the tensor names and shapes, cross-checked against the pickled config, and
written to the metadata together with provenance (source file, epoch, step, config JSON).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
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


@contextlib.contextmanager
def yacs_available():
    """Makes `yacs.config.CfgNode` importable for unpickling; restores sys.modules afterwards."""
    try:
        importlib.import_module("yacs.config")
        yield
        return
    except ImportError:
        pass
    saved = {k: sys.modules.get(k) for k in ("yacs", "yacs.config")}
    yacs = types.ModuleType("yacs")
    config = types.ModuleType("yacs.config")
    config.CfgNode = CfgNode
    yacs.config = config
    sys.modules["yacs"], sys.modules["yacs.config"] = yacs, config
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                sys.modules.pop(k, None)
            else:
                sys.modules[k] = v


class _StubUnpickler(pickle.Unpickler):
    """Unpickles a torch zip's data.pkl: storages from the zip records, unknown classes stubbed."""

    def __init__(self, data, archive: zipfile.ZipFile, prefix: str, stubbed: list):
        super().__init__(data)
        self.archive, self.prefix, self.stubbed = archive, prefix, stubbed
        self.storages: Dict[str, torch.Tensor] = {}

    def find_class(self, module, name):
        if (module, name) == ("torch._utils", "_rebuild_tensor_v2"):
            return _rebuild_tensor
        try:
            return super().find_class(module, name)
        except (ImportError, AttributeError):
            self.stubbed.append(f"{module}.{name}")
            return type(name, (CfgNode,), {"__module__": module})

    def persistent_load(self, saved_id):
        kind, storage_type, key, _location, numel = saved_id
        if kind != "storage":
            raise pickle.UnpicklingError(f"unsupported persistent id {kind!r}")
        if key not in self.storages:
            dtype = storage_type.dtype
            raw = bytearray(self.archive.read(f"{self.prefix}/data/{key}"))
            flat = torch.frombuffer(raw, dtype=dtype) if raw else torch.empty(0, dtype=dtype)
            self.storages[key] = flat[:numel]
        return self.storages[key]


def _rebuild_tensor(storage, offset, size, stride, requires_grad=False, *_):
    """torch._utils._rebuild_tensor_v2 on a flat tensor standing for the storage."""
    t = storage.as_strided(tuple(size), tuple(stride), offset)
    t.requires_grad_(requires_grad)
    return t


def read_torch_zip(path: str) -> Tuple[object, list]:
    """Loads a torch.save zip without importing the pickled classes' modules.

    Returns (object, names of the classes replaced by dict stand-ins). Storages are read from
    the zip records (little-endian, CPU).
    """
    with zipfile.ZipFile(path) as archive:
        pkl = [n for n in archive.namelist() if n.endswith("/data.pkl")]
        if len(pkl) != 1:
            raise ValueError(f"{path}: not a torch zip checkpoint (no single data.pkl)")
        prefix = pkl[0][: -len("/data.pkl")]
        stubbed: list = []
        obj = _StubUnpickler(io.BytesIO(archive.read(pkl[0])), archive, prefix, stubbed).load()
    return obj, sorted(set(stubbed))


def load_checkpoint(path: str) -> dict:
    """A Lightning checkpoint on the CPU: torch.load with yacs available or stubbed, and, when
    other pickled classes cannot be imported, the zip records read directly with stand-ins."""
    try:
        with yacs_available():
            ckpt = torch.load(path, map_location="cpu")
    except (AttributeError, ModuleNotFoundError):
        try:
            ckpt, _ = read_torch_zip(path)
        except (zipfile.BadZipFile, pickle.UnpicklingError, KeyError) as e:
            raise ValueError(f"{path}: cannot unpickle the checkpoint ({e})") from None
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
