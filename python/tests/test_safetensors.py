"""safetensors reader/writer: byte layout, dtypes, metadata and malformed files."""

import json
import struct

import numpy as np
import pytest
import torch

from spvloc_train.safetensors_io import load, load_file, load_metadata, save_file


def test_byte_layout_matches_the_format(tmp_path):
    path = tmp_path / "a.safetensors"
    save_file({"w": torch.tensor([[1.0, -2.0]]), "b": torch.tensor([3], dtype=torch.int64)},
              str(path), {"architecture": "mini"})  # fmt: skip
    raw = path.read_bytes()
    (n,) = struct.unpack("<Q", raw[:8])
    assert n % 8 == 0
    header = json.loads(raw[8 : 8 + n])
    assert header["__metadata__"] == {"architecture": "mini"}
    assert header["w"] == {"dtype": "F32", "shape": [1, 2], "data_offsets": [0, 8]}
    assert header["b"] == {"dtype": "I64", "shape": [1], "data_offsets": [8, 16]}
    assert raw[8 + n :] == struct.pack("<ff", 1.0, -2.0) + struct.pack("<q", 3)


def test_reads_a_hand_written_file(tmp_path):
    header = {"x": {"dtype": "F16", "shape": [2], "data_offsets": [0, 4]},
              "y": {"dtype": "BF16", "shape": [1], "data_offsets": [4, 6]},
              "__metadata__": {"k": "v"}}  # fmt: skip
    text = json.dumps(header).encode()
    data = np.array([0.5, -4.0], dtype="<f2").tobytes() + struct.pack("<H", 0x3FC0)  # bf16 1.5
    path = tmp_path / "h.safetensors"
    path.write_bytes(struct.pack("<Q", len(text)) + text + data)
    tensors, meta = load(str(path))
    assert meta == {"k": "v"} and load_metadata(str(path)) == {"k": "v"}
    assert tensors["x"].dtype == torch.float16 and tensors["x"].tolist() == [0.5, -4.0]
    assert tensors["y"].dtype == torch.bfloat16 and tensors["y"].float().item() == 1.5


@pytest.mark.parametrize("dtype", [torch.float32, torch.float16, torch.bfloat16, torch.float64,
                                   torch.int32, torch.uint8, torch.bool])  # fmt: skip
def test_roundtrip_dtypes(tmp_path, dtype):
    torch.manual_seed(0)
    t = (torch.randn(3, 4, 2) * 10).to(dtype)
    path = str(tmp_path / "r.safetensors")
    save_file({"t": t, "s": t[0, 0].clone(), "e": t[:0]}, path)
    back = load_file(path)
    assert list(back) == ["t", "s", "e"]
    for k, ref in (("t", t), ("s", t[0, 0]), ("e", t[:0])):
        assert back[k].dtype == dtype and back[k].shape == ref.shape and torch.equal(back[k], ref)


def test_non_contiguous_and_numpy_inputs(tmp_path):
    t = torch.arange(12.0).reshape(3, 4).t()
    path = str(tmp_path / "n.safetensors")
    save_file({"t": t, "n": np.arange(3, dtype=np.float32)}, path)
    back = load_file(path)
    assert torch.equal(back["t"], t) and back["n"].tolist() == [0, 1, 2]


def test_rejects_bad_input(tmp_path):
    with pytest.raises(TypeError, match="metadata"):
        save_file({"a": torch.zeros(1)}, str(tmp_path / "m.safetensors"), {"a": 1})
    with pytest.raises(TypeError, match="'a'"):
        save_file({"a": [1.0]}, str(tmp_path / "m.safetensors"))


def _write(path, header, data):
    text = json.dumps(header).encode()
    path.write_bytes(struct.pack("<Q", len(text)) + text + data)


def test_rejects_malformed_files(tmp_path):
    p = tmp_path / "bad.safetensors"
    p.write_bytes(b"\x01\x02")
    with pytest.raises(ValueError, match="too short"):
        load(str(p))
    p.write_bytes(struct.pack("<Q", 1000) + b"{}")
    with pytest.raises(ValueError, match="exceeds"):
        load(str(p))
    _write(p, {"w": {"dtype": "F32", "shape": [3], "data_offsets": [0, 8]}}, b"\0" * 8)
    with pytest.raises(ValueError, match="'w' has 8 bytes, expected 12"):
        load(str(p))
    _write(p, {"w": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}}, b"\0" * 4)
    with pytest.raises(ValueError, match="outside"):
        load(str(p))
    _write(p, {"w": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]}}, b"\0" * 8)
    with pytest.raises(ValueError, match="trailing"):
        load(str(p))
    _write(p, {"w": {"dtype": "Q7", "shape": [1], "data_offsets": [0, 4]}}, b"\0" * 4)
    with pytest.raises(ValueError, match="malformed"):
        load(str(p))
