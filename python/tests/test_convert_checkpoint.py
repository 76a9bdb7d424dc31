"""Conversion of a Lightning checkpoint with a pickled yacs CfgNode, without yacs installed."""

import importlib.util
import os
import subprocess
import sys
import types

import pytest
import torch

from spvloc_train import safetensors_io
from spvloc_train.convert_checkpoint import convert, read_torch_zip
from spvloc_train.export import load_weights
from spvloc_train.model import build_model

PACKAGE_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
ENV = {"PYTHONPATH": PACKAGE_ROOT, "OMP_NUM_THREADS": "1"}


def _make_yacs_stub():
    """A minimal frozen yacs CfgNode, pickled under its real module path yacs.config.CfgNode."""
    yacs = types.ModuleType("yacs")
    config = types.ModuleType("yacs.config")

    class CfgNode(dict):
        def __init__(self, init=None):
            super().__init__()
            for k, v in (init or {}).items():
                self[k] = CfgNode(v) if isinstance(v, dict) else v
            self.__dict__["__immutable__"] = True
            self.__dict__["__deprecated_keys__"] = set()
            self.__dict__["__renamed_keys__"] = {}
            self.__dict__["__new_allowed__"] = False

        def __getattr__(self, name):
            if name in self:
                return self[name]
            raise AttributeError(name)

    CfgNode.__module__ = "yacs.config"
    CfgNode.__qualname__ = "CfgNode"
    config.CfgNode = CfgNode
    yacs.config = config
    return yacs, config


def _write_fake_checkpoint(path, state_dict, backbone="efficient_s", pano_size=(128, 256),
                           extra=None):  # fmt: skip
    yacs, config = _make_yacs_stub()
    model_cfg = {} if backbone is None else {"IMAGE_BACKBONE": backbone}
    cfg = config.CfgNode({
        "MODEL": {**model_cfg, "DESC_LENGTH": 256, "DECODER_RESOLUTION": (256, 256),
                  "PANO_ENCODE_NORMALS": False, "LEARN_FOV": True},
        "INPUT": {"IMG_SIZE": (256, 256)},
        "RENDER": {"PANO_SIZE": pano_size, "IMG_SIZE": (256, 256)},
        "SEED": 42,
    })  # fmt: skip
    ckpt = {
        "epoch": 24,
        "global_step": 41850,
        "pytorch-lightning_version": "2.0.2",
        "state_dict": state_dict,
        "hyper_parameters": {"config": cfg},
        "optimizer_states": [{"state": {}, "param_groups": [{"lr": 2.5e-4, "params": [0]}]}],
        "lr_schedulers": [{"milestones": {12: 1, 18: 1}, "gamma": 0.5}],
        **(extra or {}),
    }
    saved = {k: sys.modules.get(k) for k in ("yacs", "yacs.config")}
    sys.modules["yacs"], sys.modules["yacs.config"] = yacs, config
    try:
        torch.save(ckpt, path)
    finally:
        for k, v in saved.items():
            if v is None:
                sys.modules.pop(k, None)
            else:
                sys.modules[k] = v


def _randomised(name):
    """Default init (random convs) plus random BN statistics and non-zero head outputs."""
    torch.manual_seed(1)
    model = build_model(name)
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.normal_(0, 0.1)
                m.running_var.uniform_(0.5, 1.5)
                m.num_batches_tracked.fill_(7)
        for p in model.gnn_loss.parameters():
            p.normal_()
        model.bounding_box_decoder.classification.output.weight.normal_()
    return model


def test_convert_paper_checkpoint_without_yacs(tmp_path):
    ckpt = str(tmp_path / "ckpt_s3d.ckpt")
    model = _randomised("paper")
    state = {k: v.clone() for k, v in model.state_dict().items()}
    assert len(state) == 1693
    _write_fake_checkpoint(ckpt, state)
    assert "yacs" not in sys.modules and importlib.util.find_spec("yacs") is None
    out = str(tmp_path / "paper.safetensors")
    meta = convert(ckpt, out)
    assert "yacs" not in sys.modules
    tensors, file_meta = safetensors_io.load(out)
    assert file_meta == meta
    assert meta["architecture"] == "paper" and meta["query_size"] == "256"
    assert meta["source"] == "ckpt_s3d.ckpt" and meta["source_epoch"] == "24"
    assert meta["source_global_step"] == "41850"
    assert meta["source_input_img_size"] == "256x256"
    assert '"IMAGE_BACKBONE": "efficient_s"' in meta["source_config"]
    dropped = {k for k in state if k.startswith("gnn_loss.") or k.endswith("num_batches_tracked")}
    assert len(dropped) == 10 + sum(1 for k in state if k.endswith("num_batches_tracked"))
    assert set(tensors) == set(state) - dropped
    with torch.no_grad():
        for t in model.state_dict().values():
            t.zero_()
    load_weights(out, model)  # strict apart from the dropped entries
    own = model.state_dict()
    for k, v in tensors.items():
        assert torch.equal(own[k], state[k]), k


def test_cli_in_a_fresh_interpreter(tmp_path):
    ckpt = str(tmp_path / "mini.ckpt")
    _write_fake_checkpoint(ckpt, _randomised("mini").state_dict(), backbone=None)
    out = str(tmp_path / "mini.safetensors")
    proc = subprocess.run(
        [sys.executable, "-m", "spvloc_train.convert_checkpoint", ckpt, out, "--dtype", "f16"],
        capture_output=True, text=True, env=ENV,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "architecture mini" in proc.stdout
    tensors = safetensors_io.load_file(out)
    assert tensors["panorama_embedder.c1.weight"].dtype == torch.float16
    proc = subprocess.run(
        [sys.executable, "-m", "spvloc_train.convert_checkpoint", out + ".missing", out],
        capture_output=True, text=True, env=ENV,
    )  # fmt: skip
    assert proc.returncode == 1 and "error:" in proc.stderr and ".missing" in proc.stderr


def test_convert_detects_mini_and_rejects_contradictions(tmp_path):
    ckpt = str(tmp_path / "mini.ckpt")
    state = _randomised("mini").state_dict()
    _write_fake_checkpoint(ckpt, state, backbone="resnet18")
    with pytest.raises(ValueError, match="IMAGE_BACKBONE='resnet18' contradicts the weights"):
        convert(ckpt, str(tmp_path / "x.safetensors"))
    state = dict(state)
    state["bounding_box_decoder.classification.output.weight"] = torch.zeros(70, 64, 1, 1)
    _write_fake_checkpoint(ckpt, state, backbone=None)
    with pytest.raises(ValueError, match="matches no configuration; closest is 'mini'"):
        convert(ckpt, str(tmp_path / "x.safetensors"))
    assert "yacs" not in sys.modules


def test_convert_rejects_other_pano_size(tmp_path):
    ckpt = str(tmp_path / "m.ckpt")
    _write_fake_checkpoint(ckpt, _randomised("mini").state_dict(), backbone=None, pano_size=(64, 128))
    with pytest.raises(ValueError, match=r"PANO_SIZE=\[64, 128\] is not \[128, 256\]"):
        convert(ckpt, str(tmp_path / "x.safetensors"))


def _module_class(module: str, name: str, base=dict, reduce=None):
    """A class pickled under `module.name`, registered in sys.modules for torch.save; `reduce`
    makes its instances pickle as a call (what a malicious checkpoint does)."""
    mod = types.ModuleType(module)
    attrs = {"__module__": module, "__qualname__": name}
    if reduce is not None:
        attrs["__reduce__"] = lambda self: reduce
    cls = type(name, (base,), attrs)
    setattr(mod, name, cls)
    return mod, cls


def _save_with_module(path, state, module, extra):
    """Saves a checkpoint with `extra` entries whose classes live in the module extra[0], which
    (and whose parent packages) this interpreter does not have."""
    parts = module.split(".")
    names = [".".join(parts[:i]) for i in range(1, len(parts) + 1)]
    saved = {n: sys.modules.get(n) for n in names}
    for n in names[:-1]:
        sys.modules[n] = types.ModuleType(n)
    sys.modules[module] = extra[0]
    try:
        _write_fake_checkpoint(path, state, backbone=None, extra=extra[1])
    finally:
        for n, m in saved.items():
            if m is None:
                sys.modules.pop(n)
            else:
                sys.modules[n] = m


def test_lightning_attribute_dict_reads_as_a_dict(tmp_path):
    """Lightning pickles its hparams as AttributeDict; the stand-in reads it as a dict."""
    module = "pytorch_lightning.utilities.parsing"
    mod, cls = _module_class(module, "AttributeDict")
    ckpt = str(tmp_path / "pl.ckpt")
    state = _randomised("mini").state_dict()
    _save_with_module(ckpt, state, module, (mod, {"hparams": cls(lr=1e-3)}))
    obj = read_torch_zip(ckpt)
    assert obj["hparams"] == {"lr": 1e-3}
    for k, v in state.items():
        assert torch.equal(obj["state_dict"][k], v) and obj["state_dict"][k].dtype == v.dtype, k
    out = str(tmp_path / "pl.safetensors")
    assert convert(ckpt, out)["architecture"] == "mini"
    load_weights(out, build_model("mini"))


@pytest.mark.parametrize("payload", ["system", "eval", "subprocess", "import", "unknown_class"])
def test_malicious_checkpoints_run_nothing(tmp_path, payload):
    """A pickle that would call os.system, eval, subprocess.call or __import__, or construct a
    class of another module, hidden in an otherwise valid checkpoint: refused with the global's
    name, nothing runs, nothing is written, the CLI exits 1."""
    marker = tmp_path / "pwned"
    command = f"touch {marker}"
    calls = {
        "system": (os.system, (command,)),
        "eval": (eval, (f"__import__('os').system({command!r})",)),
        "subprocess": (subprocess.call, (["touch", str(marker)],)),
        "import": (__import__, ("os",)),
        "unknown_class": None,
    }
    module = "innocent_looking"
    mod, cls = _module_class(module, "Callback", reduce=calls[payload])
    ckpt = str(tmp_path / "evil.ckpt")
    hidden = {"callbacks": {"ModelCheckpoint": [cls()]}}
    _save_with_module(ckpt, _randomised("mini").state_dict(), module, (mod, hidden))
    refused = {"system": "posix.system", "eval": "builtins.eval", "subprocess": "subprocess.call",
               "import": "builtins.__import__", "unknown_class": "innocent_looking.Callback"}[payload]
    out = str(tmp_path / "evil.safetensors")
    with pytest.raises(ValueError, match=f"refusing the pickled global {refused}"):
        convert(ckpt, out)
    proc = subprocess.run([sys.executable, "-m", "spvloc_train.convert_checkpoint", ckpt, out],
                          capture_output=True, text=True, env=ENV)
    assert proc.returncode == 1 and refused in proc.stderr, proc.stderr
    assert not marker.exists() and not os.path.exists(out)


def test_zip_reader_matches_torch_load(tmp_path):
    base = torch.arange(24.0).reshape(4, 6)
    obj = {"view": base[1:, 2:5], "same": base, "t": base.t(), "i": torch.tensor([1, -2]),
           "p": torch.nn.Parameter(torch.ones(3)), "h": torch.ones(2, dtype=torch.float16),
           "e": torch.zeros(0), "s": torch.tensor(5.0)}  # fmt: skip
    path = str(tmp_path / "z.pt")
    torch.save(obj, path)
    ours = read_torch_zip(path)
    ref = torch.load(path)  # our own file: the trusted loader is the oracle here
    assert set(ours) == set(ref)
    for k in ref:
        assert ours[k].dtype == ref[k].dtype and torch.equal(ours[k], ref[k]), k
    assert isinstance(ours["p"], torch.nn.Parameter)
