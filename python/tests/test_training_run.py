# SPDX-License-Identifier: Apache-2.0
"""End to end on the mini model: a loss decreases when overfitting one synthesised batch, the
trainer runs, resumes and exports, and the export reloads to identical outputs."""
import json
import os
import shutil

import numpy as np
import pytest
import torch

from spvloc_train import data as data_mod
from spvloc_train import export as export_mod
from spvloc_train import losses as losses_mod
from spvloc_train import safetensors_io
from spvloc_train import train as train_mod
from spvloc_train.model import build_model

try:
    data_mod.import_binding()
except ImportError as e:  # pragma: no cover - CI builds the module
    pytest.skip(f"spvloc_py not built: {e}", allow_module_level=True)


def tiny_config(tmp_path, steps=4, **train):
    cfg = train_mod.load_config(os.path.join(os.path.dirname(__file__), "..", "configs",
                                             "mini.yaml"))
    # Direct-render validation (no test set on disk) and 2 queries of one home per batch, so
    # that the wrong-room negatives and the ranking term run.
    cfg["data"].update(val_homes=1, val_queries_per_home=2, val_grid_step_m=2.0, val_testset="",
                       queries_per_home=2)
    cfg["train"].update(batch_size=2, steps=steps, log_every=1, val_every=steps, ckpt_every=2,
                        threads=1, **train)
    return cfg


@pytest.mark.parametrize("bf16", [False, True])
def test_loss_decreases_overfitting_one_batch(bf16):
    torch.manual_seed(0)
    model = build_model("mini")
    model.train()
    batches = data_mod.OnlineBatches(data_mod.DataConfig(), 128, 2, seed=5, augment=False)
    b = batches.batch(0)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    history = []
    for _ in range(30):
        out = train_mod.forward_batch(model, b, bf16=bf16)
        terms = train_mod.batch_losses(model, model.gnn_loss, b, out, True)
        total = model.gnn_loss(terms)
        opt.zero_grad()
        total.backward()
        opt.step()
        history.append({k: float(v) for k, v in terms.items()})
    first, last = history[0], history[-1]
    # Every supervised term that is non-zero at the start goes down on the memorised batch.
    for name in ("classification", "mask", "translation", "rotation"):
        match = [k for k in first if name in k]
        assert match, f"no loss term named like {name}: {sorted(first)}"
        for k in match:
            assert last[k] < first[k], (k, first[k], last[k])


def test_bf16_forward_matches_fp32():
    """The bf16 autocast forward returns fp32 outputs within bf16 rounding of the fp32 pass, and
    its losses agree to a few percent."""
    torch.manual_seed(0)
    model = build_model("mini").eval()
    b = data_mod.OnlineBatches(data_mod.DataConfig(), 128, 2, seed=5, augment=False).batch(0)
    with torch.no_grad():
        x = train_mod.forward_batch(model, b)
        y = train_mod.forward_batch(model, b, bf16=True)
        lx = model.gnn_loss(train_mod.batch_losses(model, model.gnn_loss, b, x, True))
        ly = model.gnn_loss(train_mod.batch_losses(model, model.gnn_loss, b, y, True))
    assert x.keys() == y.keys()
    for k in x:
        assert y[k].dtype == torch.float32, k
        scale = float(x[k].abs().max()) + 1e-6
        assert float((x[k] - y[k]).abs().max()) < 0.1 * scale, k
    assert not torch.equal(x["cls"], y["cls"])  # the autocast really ran in bf16
    assert abs(float(lx) - float(ly)) < 0.05 * abs(float(lx)), (float(lx), float(ly))


def test_train_resume_export(tmp_path):
    out = str(tmp_path / "run")
    cfg = tiny_config(tmp_path, steps=2)
    best = train_mod.train(cfg, out)
    assert os.path.exists(os.path.join(out, "last.pt"))
    assert os.path.exists(os.path.join(out, "val_set.pt"))  # reused by the resume below
    assert set(best) >= {"recall_1m", "median_t_all_m", "step"}
    # Resume to a longer run: continues at step 2, the schedule and optimiser state restored.
    cfg["train"]["steps"] = 3
    train_mod.train(cfg, out, resume=True)
    ck = torch.load(os.path.join(out, "last.pt"), map_location="cpu")
    assert ck["step"] == 3
    lines = [json.loads(l) for l in open(os.path.join(out, "metrics.jsonl"))]
    assert [l["step"] for l in lines if "total" in l] == [1, 2, 3]
    assert all("ranking" in l and "negatives" in l for l in lines if "total" in l)
    log_text = open(os.path.join(out, "train.log")).read()
    assert "resumed from" in log_text
    assert "config.yaml updated: train.steps 2 -> 3" in log_text  # the file says what ran
    assert train_mod.load_config(os.path.join(out, "config.yaml"))["train"]["steps"] == 3

    # A checkpoint copied alone into a new folder resumes with the config it carries (the
    # tiny one here, not the --config file's).
    moved = tmp_path / "moved"
    moved.mkdir()
    shutil.copy(os.path.join(out, "last.pt"), moved / "last.pt")
    config_path = os.path.join(os.path.dirname(__file__), "..", "configs", "mini.yaml")
    train_mod.main(["--config", config_path, "--out", str(moved), "--resume", "--steps", "4",
                    "--lr", "1e-3"])
    ck = torch.load(moved / "last.pt", map_location="cpu")
    assert ck["step"] == 4
    # --lr on a resume restarts the schedule from the new rate: two decays by step 4.
    group = ck["optimizer"]["param_groups"][0]
    assert group["initial_lr"] == 1e-3 and group["lr"] == pytest.approx(2.5e-4)
    resumed = train_mod.load_config(str(moved / "config.yaml"))
    assert resumed["data"]["val_testset"] == "" and resumed["train"]["batch_size"] == 2

    # The best export reloads into a model with identical outputs.
    path = os.path.join(out, "best.safetensors")
    _, meta = safetensors_io.load(path)
    assert meta["architecture"] == "mini"
    assert json.loads(meta["training_config"])["model"] == "mini"
    assert int(meta["steps"]) >= 1 and "recall_1m" in json.loads(meta["validation"])
    assert meta["train_home_seeds"].startswith("[0, ") and meta["val_home_seeds"]
    reference = build_model("mini")
    reference.load_state_dict(torch.load(os.path.join(out, "best.pt"))["model"])
    loaded = export_mod.load_weights(path)
    reference.eval()
    loaded.eval()
    b = data_mod.OnlineBatches(data_mod.DataConfig(), 128, 1, seed=9, augment=False).batch(0)
    with torch.no_grad():
        x = train_mod.forward_batch(reference, b)
        y = train_mod.forward_batch(loaded, b)
    for k in x:
        assert torch.equal(x[k], y[k]), k

    # A new run initialised from the export starts from its weights (0 steps: nothing trained).
    cfg["train"]["steps"] = 0
    out_init = str(tmp_path / "run_init")
    train_mod.train(cfg, out_init, init=path)
    started = torch.load(os.path.join(out_init, "last.pt"), map_location="cpu")["model"]
    for k, v in loaded.state_dict().items():
        if not export_mod.is_training_only(k):
            assert torch.equal(started[k], v), k
    assert "initialised from" in open(os.path.join(out_init, "train.log")).read()


def test_negatives_and_ranking_train(tmp_path):
    """With 2 homes x 2 queries, the forward runs on the wrong-room pairs and both extension
    terms are finite and backpropagate into the classification head."""
    torch.manual_seed(0)
    d = data_mod.DataConfig(queries_per_home=2)
    b = data_mod.OnlineBatches(d, 128, 4, seed=3, augment=False).batch(0)
    qi, pi = b["negative_pairs"]
    assert qi.numel() > 0
    model = build_model("mini").train()
    out = train_mod.forward_batch(model, b, negatives=True)
    assert out["neg_cls_logits"].shape == (qi.numel(), 5040, 2)
    terms = train_mod.batch_losses(model, model.gnn_loss, b, out, True)
    assert {"negatives", "ranking"} <= set(terms)
    tc = dict(train_mod.DEFAULTS["train"], negative_weight=1.0, ranking_weight=0.5)
    total = train_mod.total_loss(model.gnn_loss, terms, tc)
    reference = model.gnn_loss({k: v for k, v in terms.items() if k not in ("negatives",
                                                                          "ranking")})
    assert float(total) > float(reference)
    total.backward()
    assert model.bounding_box_decoder.classification.output.weight.grad.abs().sum() > 0
    # Without the option the forward leaves the pairs out and the terms are absent.
    out = train_mod.forward_batch(model, b)
    assert "neg_cls_logits" not in out
    assert "ranking" not in train_mod.batch_losses(model, model.gnn_loss, b, out, True)


def test_mask_pairs_rotate_and_match_the_full_decoder():
    assert train_mod.mask_pairs(2, 5, 0, 7) is None and train_mod.mask_pairs(2, 5, 5, 7) is None
    assert train_mod.mask_pairs(2, 5, 2, 0).tolist() == [0, 1, 5, 6]
    assert train_mod.mask_pairs(2, 5, 2, 4).tolist() == [4, 0, 9, 5]  # slots 4 and 0
    torch.manual_seed(0)
    b = data_mod.OnlineBatches(data_mod.DataConfig(), 128, 2, seed=3, augment=False).batch(0)
    model = build_model("mini").eval()
    index = train_mod.mask_pairs(2, b["panos_per_query"], 2, 3)
    with torch.no_grad():
        full = train_mod.forward_batch(model, b)
        part = train_mod.forward_batch(model, b, mask_index=index)
    assert part["mask"].shape[0] == 4
    torch.testing.assert_close(part["mask"], full["mask"][index])
    terms = train_mod.batch_losses(model, model.gnn_loss, b, part, True, mask_index=index)
    expected = losses_mod.mask_loss(full["mask"][index], b["mask"][index])
    assert float(terms["mask"]) == pytest.approx(float(expected), rel=1e-6)


def test_validation_on_a_cut_test_set(tmp_path):
    """data.val_testset: the crops of a set cut by scripts/make_testset.sh, resized to the query
    size, with the pose of each row (panorama position, corrected-roll angles)."""
    import subprocess

    root = os.path.join(os.path.dirname(__file__), "..", "..")
    spvloc = os.path.join(os.environ.get("SPVLOC_BUILD_DIR", os.path.join(root, "build")),
                          "bin", "spvloc")
    if not os.path.exists(spvloc):
        pytest.skip(f"spvloc CLI not built ({spvloc}); set SPVLOC_BUILD_DIR")
    data_dir = tmp_path / "val"
    home = data_dir / "home_40000000"
    subprocess.run([spvloc, "synth", "--seed", "40000000", "--furnished", "--out", str(home)],
                   check=True, capture_output=True, timeout=300)
    set_dir = data_dir / "testset_90_10_10"
    subprocess.run([spvloc, "testset", str(home), "--out", str(set_dir), "--fov", "90",
                    "--per-pano", "1", "--seed", "1"], check=True, capture_output=True,
                   timeout=300)
    rows = (set_dir / "testset.csv").read_text().splitlines()[1:]
    d = data_mod.DataConfig(val_testset=str(set_dir))
    homes = data_mod.validation_set(d, 128, seed=0)
    assert len(homes) == 1 and homes[0].seed == 40000000
    h = homes[0]
    assert h.query.shape == (len(rows), 3, 128, 128)
    assert torch.allclose(h.fov, torch.full((len(rows),), np.pi / 2))
    first = rows[0].split(",")
    np.testing.assert_allclose(h.position_m[0], [float(v) / 1000 for v in first[8:11]])
    yaw, pitch, roll = (float(v) for v in first[3:6])
    target = data_mod.import_binding().rotation_target(yaw, pitch, roll)
    np.testing.assert_allclose(h.log_q[0], target, atol=1e-9)
    assert len(h.grid_m) == h.grid_pano.shape[0] > 0
    m = train_mod.validate(build_model("mini").eval(), homes)
    assert m["val_queries"] == len(rows)
    # A home of the training seeds, or a set without its metadata, is refused by name.
    with pytest.raises(ValueError, match="training home"):
        overlapping = data_mod.DataConfig(val_testset=str(set_dir), val_seed_start=0,
                                          train_seed_start=39_000_000, train_homes=2_000_000)
        data_mod.validation_set(overlapping, 128, seed=0)
    with pytest.raises(ValueError, match="no testset.csv"):
        data_mod.validation_set(data_mod.DataConfig(val_testset=str(tmp_path)), 128, seed=0)


def test_validation_localizes_against_a_grid():
    torch.manual_seed(0)
    d = data_mod.DataConfig(val_homes=1, val_queries_per_home=2, val_grid_step_m=1.5)
    homes = data_mod.validation_set(d, 128, seed=1)
    assert len(homes) == 1 and homes[0].grid_pano.shape[1:] == (1, 128, 256)
    model = build_model("mini").eval()
    m = train_mod.validate(model, homes)
    assert m["val_queries"] == 2
    assert 0.0 <= m["recall_1m"] <= 1.0 and np.isfinite(m["median_t_all_m"])


def test_trained_export_runs_identically_in_the_cpp_runtime(tmp_path):
    """export -> safetensors -> C++ network (tests/nn parity check) == PyTorch, at every stage,
    on weights changed by training steps (BN statistics and heads no longer at their init)."""
    import subprocess
    import sys

    exe = os.path.join(os.environ.get("SPVLOC_BUILD_DIR", ""), "bin", "spvloc_tests_nn")
    if not os.path.exists(exe):
        pytest.skip(f"C++ nn tests not built ({exe}); set SPVLOC_BUILD_DIR")
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tools"))
    import make_parity

    torch.manual_seed(3)
    model = build_model("mini")
    model.train()
    b = data_mod.OnlineBatches(data_mod.DataConfig(), 128, 2, seed=4, augment=False).batch(0)
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    for _ in range(3):
        out = train_mod.forward_batch(model, b)
        total = model.gnn_loss(train_mod.batch_losses(model, model.gnn_loss, b, out, True))
        opt.zero_grad()
        total.backward()
        opt.step()
    cfg = tiny_config(tmp_path)
    train_mod.export_best(str(tmp_path), model, cfg, 3, {"recall_1m": 0.0})
    os.replace(tmp_path / "best.safetensors", tmp_path / "mini.safetensors")
    loaded = export_mod.load_weights(str(tmp_path / "mini.safetensors")).eval()
    gen = torch.Generator().manual_seed(11)
    query = make_parity.make_query(128, gen)
    pano = make_parity.make_panos(2, gen)
    stages = make_parity.run_stages(loaded, query, pano, torch.tensor([1.1]))
    meta = dict(export_mod.architecture_metadata(loaded.config), panos="2")
    safetensors_io.save_file(stages, str(tmp_path / "mini_io.safetensors"), meta)
    env = dict(os.environ, SPVLOC_PARITY_DIR=str(tmp_path))
    r = subprocess.run([exe, "-tc=*mini network matches*"], env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "1 passed" in r.stdout


def test_compact_checkpoint_resumes_with_fp32_moments(tmp_path):
    """The committed checkpoint's format: Adam's moments stored in bf16, cast back to the
    parameters' fp32 by a resume, within bf16 rounding of the originals."""
    torch.manual_seed(0)
    model = torch.nn.Linear(64, 32)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    for _ in range(3):
        opt.zero_grad()
        model(torch.randn(8, 64)).square().mean().backward()
        opt.step()
    src, dst = str(tmp_path / "last.pt"), str(tmp_path / "compact.pt")
    train_mod.save_checkpoint(src, model=model.state_dict(), optimizer=opt.state_dict(), step=3)
    assert train_mod.compact_checkpoint(src, dst) == 3
    stored = torch.load(dst)["optimizer"]["state"][0]
    assert stored["exp_avg"].dtype == torch.bfloat16
    resumed = torch.optim.Adam(model.parameters(), lr=1e-3)
    resumed.load_state_dict(torch.load(dst)["optimizer"])
    for p in model.parameters():
        new, old = resumed.state[p], opt.state[p]
        assert new["exp_avg_sq"].dtype == torch.float32
        torch.testing.assert_close(new["exp_avg_sq"], old["exp_avg_sq"], rtol=2**-8, atol=0)
        torch.testing.assert_close(new["exp_avg"], old["exp_avg"], rtol=2**-8, atol=0)
