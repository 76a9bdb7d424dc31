"""Weight export: inference state dict, architecture metadata, strict loading."""

import pytest
import torch

from spvloc_train import safetensors_io
from spvloc_train.export import export_model, load_weights
from spvloc_train.model import build_model


def test_export_roundtrip_mini(tmp_path):
    torch.manual_seed(0)
    model = build_model("mini").eval()
    with torch.no_grad():
        for p in model.parameters():
            p.add_(torch.randn_like(p) * 0.01)
        for m in model.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.normal_(0, 0.1)
    path = str(tmp_path / "mini.safetensors")
    export_model(model, path, provenance={"run": "test", "architecture": "paper"})
    tensors, meta = safetensors_io.load(path)
    assert meta == {"run": "test", "architecture": "mini", "query_size": "128",
                    "pano_size": "128x256", "classes": "6", "format_version": "1",
                    "query_normalization": "imagenet"}  # fmt: skip
    assert not any(k.startswith("gnn_loss.") or "num_batches_tracked" in k for k in tensors)
    assert all(v.dtype == torch.float32 for v in tensors.values())
    loaded = load_weights(path).eval()
    x = torch.randn(1, 3, 128, 128)
    with torch.no_grad():
        torch.testing.assert_close(loaded.encode_query(x)[1], model.encode_query(x)[1])
    for k, v in model.state_dict().items():
        if k in tensors:
            assert torch.equal(loaded.state_dict()[k], v), k


def test_half_precision_export(tmp_path):
    model = build_model("mini")
    path = str(tmp_path / "h.safetensors")
    export_model(model, path, dtype=torch.bfloat16)
    tensors = safetensors_io.load_file(path)
    assert tensors["pose_estimator_mlp.fc1.weight"].dtype == torch.bfloat16
    loaded = load_weights(path, build_model("mini"))
    w = loaded.pose_estimator_mlp.fc1.weight
    assert w.dtype == torch.float32
    torch.testing.assert_close(w, model.pose_estimator_mlp.fc1.weight, rtol=1e-2, atol=1e-2)


def test_wrong_configuration_raises(tmp_path):
    path = str(tmp_path / "mini.safetensors")
    export_model(build_model("mini"), path)
    with pytest.raises(ValueError, match="'architecture' is 'mini'.*'paper'"):
        load_weights(path, build_model("paper"))
    tensors, meta = safetensors_io.load(path)
    del tensors["pano_bb_compress.conv1.bias"]
    tensors["extra"] = torch.zeros(1)
    tensors["pose_estimator_mlp.fc1.weight"] = torch.zeros(2, 2)
    safetensors_io.save_file(tensors, path, meta)
    with pytest.raises(ValueError, match="missing.*conv1.bias.*unexpected.*extra.*fc1.weight"):
        load_weights(path)


def test_cli_exports_a_training_checkpoint(tmp_path):
    import os
    import subprocess
    import sys

    model = build_model("mini")
    ckpt = str(tmp_path / "last.pt")
    torch.save({"model": model.state_dict(), "optimizer": {"state": {}}, "step": 3}, ckpt)
    out = str(tmp_path / "mini.safetensors")
    root = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
    proc = subprocess.run(
        [sys.executable, "-m", "spvloc_train.export", "--config", "mini", ckpt, out],
        capture_output=True, text=True, env={"PYTHONPATH": root, "OMP_NUM_THREADS": "1"},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    tensors, meta = safetensors_io.load(out)
    assert meta["architecture"] == "mini" and meta["source"] == ckpt
    assert meta["query_normalization"] == "imagenet"
    assert torch.equal(tensors["panorama_embedder.c1.weight"], model.panorama_embedder.c1.weight)
    proc = subprocess.run(
        [sys.executable, "-m", "spvloc_train.export", "--config", "paper", ckpt, out],
        capture_output=True, text=True, env={"PYTHONPATH": root, "OMP_NUM_THREADS": "1"},
    )  # fmt: skip
    assert proc.returncode == 1 and "does not match the model" in proc.stderr


def test_query_normalization_travels_from_the_run_config_into_the_file(tmp_path):
    import os
    import subprocess
    import sys

    ckpt = str(tmp_path / "last.pt")
    torch.save({"model": build_model("mini").state_dict(), "step": 3,
                "config": {"data": {"query_normalization": "per_image"}}}, ckpt)
    root = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
    env = {"PYTHONPATH": root, "OMP_NUM_THREADS": "1"}
    for extra, expect in (([], "per_image"), (["--query-normalization", "imagenet"], "imagenet")):
        out = str(tmp_path / f"{expect}.safetensors")
        proc = subprocess.run([sys.executable, "-m", "spvloc_train.export", "--config", "mini",
                               *extra, ckpt, out], capture_output=True, text=True, env=env)
        assert proc.returncode == 0, proc.stderr
        assert safetensors_io.load(out)[1]["query_normalization"] == expect
    with pytest.raises(ValueError, match="query_normalization 'gray'"):
        export_model(build_model("mini"), str(tmp_path / "x.safetensors"),
                     query_normalization="gray")
