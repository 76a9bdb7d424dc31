"""Read and write safetensors files (pure Python + numpy/torch; there is no safetensors package).

Layout: an 8-byte little-endian header length N, N bytes of JSON header
{name: {"dtype", "shape", "data_offsets": [begin, end]}, "__metadata__": {str: str}}, padded with
spaces to a multiple of 8, then the raw little-endian tensor bytes, offsets relative to the end
of the header.
"""

from __future__ import annotations

import io
import json
import struct
from typing import Dict, Mapping, Optional, Tuple

import numpy as np
import torch

#: safetensors dtype names and their torch types.
DTYPES: Dict[str, torch.dtype] = {
    "F32": torch.float32,
    "F16": torch.float16,
    "BF16": torch.bfloat16,
    "F64": torch.float64,
    "I64": torch.int64,
    "I32": torch.int32,
    "I16": torch.int16,
    "I8": torch.int8,
    "U8": torch.uint8,
    "BOOL": torch.bool,
}
_NAMES = {v: k for k, v in DTYPES.items()}
_STORAGE = {
    t: np.dtype(n).newbyteorder("<")
    for t, n in [
        (torch.float32, "f4"), (torch.float16, "f2"), (torch.bfloat16, "i2"),
        (torch.float64, "f8"), (torch.int64, "i8"), (torch.int32, "i4"), (torch.int16, "i2"),
        (torch.int8, "i1"), (torch.uint8, "u1"), (torch.bool, "u1"),
    ]
}  # fmt: skip
METADATA_KEY = "__metadata__"
_MAX_HEADER = 100 * 1024 * 1024


def _itemsize(dtype: torch.dtype) -> int:
    return torch.empty((), dtype=dtype).element_size()


def _as_tensor(name: str, value) -> torch.Tensor:
    if isinstance(value, np.ndarray):
        value = torch.from_numpy(np.ascontiguousarray(value))
    if not isinstance(value, torch.Tensor):
        raise TypeError(f"safetensors: tensor {name!r} is a {type(value).__name__}, not a tensor")
    if value.dtype not in _NAMES:
        raise TypeError(f"safetensors: tensor {name!r} has unsupported dtype {value.dtype}")
    return value.detach().cpu().contiguous()


def save_file(
    tensors: Mapping[str, "torch.Tensor | np.ndarray"],
    path: str,
    metadata: Optional[Mapping[str, str]] = None,
) -> None:
    """Write tensors (in the mapping's order) and string metadata to path."""
    header: Dict[str, object] = {}
    if metadata:
        bad = [k for k, v in metadata.items() if not isinstance(k, str) or not isinstance(v, str)]
        if bad:
            raise TypeError(f"safetensors: metadata values must be strings (keys {bad})")
        header[METADATA_KEY] = dict(metadata)
    blobs = []
    offset = 0
    for name, value in tensors.items():
        if name == METADATA_KEY:
            raise ValueError(f"safetensors: {METADATA_KEY!r} is not a valid tensor name")
        t = _as_tensor(name, value)
        # bfloat16 has no numpy type: reinterpret the bits as int16.
        arr = (t.view(torch.int16) if t.dtype == torch.bfloat16 else t).reshape(-1).numpy()
        data = memoryview(arr.astype(arr.dtype.newbyteorder("<"), copy=False)).cast("B")
        header[name] = {
            "dtype": _NAMES[t.dtype],
            "shape": list(t.shape),
            "data_offsets": [offset, offset + len(data)],
        }
        blobs.append(data)
        offset += len(data)
    text = json.dumps(header, separators=(",", ":")).encode("utf-8")
    text += b" " * (-len(text) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(text)))
        f.write(text)
        for data in blobs:
            f.write(data)


def _read_header(f, path: str, file_size: int) -> Tuple[dict, int]:
    head = f.read(8)
    if len(head) != 8:
        raise ValueError(f"safetensors: {path}: file too short for a header length")
    (n,) = struct.unpack("<Q", head)
    if n > _MAX_HEADER or 8 + n > file_size:
        raise ValueError(f"safetensors: {path}: header length {n} exceeds the file ({file_size} B)")
    try:
        header = json.loads(f.read(n).decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"safetensors: {path}: header is not valid JSON ({e})") from None
    if not isinstance(header, dict):
        raise ValueError(f"safetensors: {path}: header is not a JSON object")
    return header, 8 + n


def load_metadata(path: str) -> Dict[str, str]:
    """Only the `__metadata__` dictionary of a file (empty when absent)."""
    with open(path, "rb") as f:
        f.seek(0, 2)
        size = f.tell()
        f.seek(0)
        header, _ = _read_header(f, path, size)
    return dict(header.get(METADATA_KEY, {}))


def load(path: str) -> Tuple[Dict[str, torch.Tensor], Dict[str, str]]:
    """(tensors in file order, metadata); validates dtypes, shapes and offsets, naming tensors."""
    with open(path, "rb") as f:
        buf = f.read()
    header, start = _read_header(io.BytesIO(buf), path, len(buf))
    metadata = header.pop(METADATA_KEY, {}) or {}
    if not isinstance(metadata, dict) or not all(isinstance(v, str) for v in metadata.values()):
        raise ValueError(f"safetensors: {path}: {METADATA_KEY} must map strings to strings")
    data_len = len(buf) - start
    entries = []
    for name, info in header.items():
        try:
            dtype = DTYPES[info["dtype"]]
            shape = [int(s) for s in info["shape"]]
            begin, end = (int(o) for o in info["data_offsets"])
        except (KeyError, TypeError, ValueError):
            raise ValueError(f"safetensors: {path}: tensor {name!r} has a malformed entry {info}")
        numel = int(np.prod(shape)) if shape else 1
        if min(shape, default=0) < 0 or end - begin != numel * _itemsize(dtype):
            raise ValueError(
                f"safetensors: {path}: tensor {name!r} has {end - begin} bytes, expected "
                f"{numel * _itemsize(dtype)} for {info['dtype']} {shape}"
            )
        if begin < 0 or end > data_len:
            raise ValueError(f"safetensors: {path}: tensor {name!r} lies outside the data section")
        entries.append((begin, end, name, dtype, shape, numel))
    # The data section must be exactly covered by the tensors, without overlaps.
    cursor = 0
    for begin, end, name, *_ in sorted(entries, key=lambda e: e[:2]):
        if begin != cursor:
            raise ValueError(f"safetensors: {path}: tensor {name!r} leaves a gap or overlaps")
        cursor = end
    if cursor != data_len:
        raise ValueError(f"safetensors: {path}: {data_len - cursor} trailing bytes after tensors")
    tensors: Dict[str, torch.Tensor] = {}
    for begin, _, name, dtype, shape, numel in entries:
        stored = _STORAGE[dtype]  # little-endian numpy type of the stored bits
        arr = np.frombuffer(buf, dtype=stored, count=numel, offset=start + begin)
        t = torch.from_numpy(arr.astype(stored.newbyteorder("="), copy=True))
        if dtype == torch.bfloat16:
            t = t.view(torch.bfloat16)
        elif dtype == torch.bool:
            t = t.to(torch.bool)
        tensors[name] = t.reshape(shape)
    return tensors, dict(metadata)


def load_file(path: str) -> Dict[str, torch.Tensor]:
    """The tensors of a file, without metadata."""
    return load(path)[0]


__all__ = ["DTYPES", "METADATA_KEY", "save_file", "load", "load_file", "load_metadata"]
