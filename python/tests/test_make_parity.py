"""make_parity.py writes every tensor of the parity contract (docs/parity.md) consistently."""

import os
import subprocess
import sys

import pytest
import torch
import torch.nn.functional as F

from spvloc_train import safetensors_io
from spvloc_train.anchors import decode_boxes, generate_anchors
from spvloc_train.export import load_state_into
from spvloc_train.model import build_model

TOOLS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools")
sys.path.insert(0, TOOLS)
import make_parity  # noqa: E402

P = 3


def contract_shapes(s, c1, c2, c, d, r, k, p):
    """Every tensor of the contract and its shape."""
    return {
        "query": (1, 3, s, s), "pano": (p, 1, 128, 256), "fov": (1,),
        "x1": (1, c1, s // 8, s // 8), "x2": (1, c2, s // 32, s // 32), "F": (1, c, 7, 7),
        "E": (1, d, s // 32, s // 32), "layout": (1, 9, s, s), "pano_feat": (p, c, 7, 15),
        "f_hat": (1, c, 3, 3), "f_tilde": (1, c, 1, 1), "corr": (p, c, 7, 15),
        "r_star": (p, r, 7, 15), "r_star_up": (p, r, 8, 18),
        "cls": (p, 5040, 2), "reg": (p, 5040, 4), "boxes": (p, 5040, 4), "score": (p,),
        "mask": (p, 1, 128, 256),
        "pose_feat": (p, k), "pose_in": (p, k), "delta_t": (p, 3), "log_q": (p, 3),
    }  # fmt: skip


@pytest.fixture(scope="module")
def parity_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("parity")
    script = os.path.join(TOOLS, "make_parity.py")
    cmd = [sys.executable, script, "--config", "mini", "--out", str(out), "--panos", str(P)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env={"OMP_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stderr
    return out


def test_weights_file(parity_dir):
    tensors, meta = safetensors_io.load(str(parity_dir / "mini.safetensors"))
    assert meta == {"architecture": "mini", "query_size": "128", "pano_size": "128x256",
                    "classes": "6", "format_version": "1"}  # fmt: skip
    own = build_model("mini").state_dict()
    assert set(tensors) == {k for k in own if not k.endswith("num_batches_tracked")}
    for k, v in tensors.items():
        assert v.dtype == torch.float32 and v.shape == own[k].shape, k
    var = [v for k, v in tensors.items() if k.endswith("running_var")]
    mean = [v for k, v in tensors.items() if k.endswith("running_mean")]
    assert all((v > 0.5).all() and (v < 1.5).all() and v.std() > 0.1 for v in var)
    assert all(v.abs().max() > 0 for v in mean)
    for key in ("bounding_box_decoder.classification.output.weight",
                "bounding_box_decoder.regression.output.weight",
                "bounding_box_decoder.correlation_model.mask_decoder.seg_out.weight"):  # fmt: skip
        assert tensors[key].abs().min() > 0, key


def test_io_file_has_every_contract_tensor(parity_dir):
    io, meta = safetensors_io.load(str(parity_dir / "mini_io.safetensors"))
    assert meta["architecture"] == "mini" and meta["panos"] == str(P)
    want = contract_shapes(128, 32, 128, 64, 64, 64, 128, P)
    assert set(io) == set(want)
    for name, shape in want.items():
        assert tuple(io[name].shape) == shape, name
        assert io[name].dtype == torch.float32 and torch.isfinite(io[name]).all(), name
    pano = io["pano"]
    assert set(pano.unique().tolist()) == {0.0, 1.0, 2.0, 3.0, 4.0, 5.0}
    assert not torch.equal(pano[0], pano[1])
    assert io["fov"].item() == pytest.approx(1.2)
    # Outputs vary visibly (the re-randomised output convs are not degenerate).
    assert io["cls"][..., 1].std() > 0.01 and io["reg"].std() > 0.5 and io["mask"].std() > 0.5


def test_io_file_is_consistent_with_the_weights(parity_dir):
    io = safetensors_io.load_file(str(parity_dir / "mini_io.safetensors"))
    model = build_model("mini").eval()
    load_state_into(model, safetensors_io.load_file(str(parity_dir / "mini.safetensors")), "mini")
    again = make_parity.run_stages(model, io["query"], io["pano"], io["fov"])
    for name, value in again.items():
        torch.testing.assert_close(value, io[name], rtol=1e-5, atol=1e-5, msg=name)
    # Derived stages, recomputed from their inputs.
    torch.testing.assert_close(io["boxes"], decode_boxes(generate_anchors(8, 18), io["reg"]))
    torch.testing.assert_close(io["score"], io["cls"][..., 1].max(dim=1).values)
    torch.testing.assert_close(io["pose_in"], F.normalize(io["pose_feat"], dim=1) * 1.2)
    up = F.interpolate(io["r_star"], size=(8, 18), mode="bilinear", align_corners=False)
    torch.testing.assert_close(io["r_star_up"], up)
    torch.testing.assert_close(io["f_tilde"], io["F"].mean(dim=(2, 3), keepdim=True))


def test_make_parity_is_deterministic(parity_dir, tmp_path):
    make_parity.make_parity("mini", str(tmp_path), panos=P)
    for name in ("mini.safetensors", "mini_io.safetensors"):
        a = safetensors_io.load_file(str(parity_dir / name))
        b = safetensors_io.load_file(str(tmp_path / name))
        assert list(a) == list(b)
        for k in a:
            torch.testing.assert_close(a[k], b[k], rtol=1e-6, atol=1e-6, msg=k)
