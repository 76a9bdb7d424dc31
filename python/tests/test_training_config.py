# SPDX-License-Identifier: Apache-2.0
"""Trainer pieces that need no compiled module: configs, schedule, augmentation, metrics."""
import os

import numpy as np
import pytest
import torch

from spvloc_train import data as data_mod
from spvloc_train import train as train_mod

CONFIGS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "configs")


@pytest.mark.parametrize("name", ["mini.yaml", "paper.yaml"])
def test_shipped_configs_parse(name):
    cfg = train_mod.load_config(os.path.join(CONFIGS, name))
    d = train_mod.data_config(cfg)
    assert d.train_homes > 0 and d.val_homes > 0
    # Training and validation homes are disjoint seed ranges.
    assert d.train_seed_start + d.train_homes <= d.val_seed_start
    assert cfg["train"]["lr"] == pytest.approx(2.5e-4)


def test_unknown_key_is_rejected(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("model: mini\ntrain:\n  batchsize: 3\n")
    with pytest.raises(ValueError, match="train.batchsize"):
        train_mod.load_config(str(p))


def test_overlapping_seeds_are_rejected():
    with pytest.raises(ValueError, match="overlap"):
        data_mod.DataConfig(train_seed_start=0, train_homes=100, val_seed_start=50)


def test_schedule_matches_reference_fractions():
    # Reference: gamma 0.5 at epochs 12 and 18 of 25.
    cfg = {"train": {"steps": 2500, "milestones": [12 / 25, 18 / 25]}}
    assert train_mod.milestones(cfg) == [1200, 1800]
    p = torch.nn.Parameter(torch.zeros(1))
    opt = torch.optim.Adam([p], lr=2.5e-4)
    sched = torch.optim.lr_scheduler.MultiStepLR(opt, train_mod.milestones(cfg), gamma=0.5)
    lrs = []
    for _ in range(2500):
        lrs.append(sched.get_last_lr()[0])
        opt.step()
        sched.step()
    assert lrs[1199] == pytest.approx(2.5e-4)
    assert lrs[1200] == pytest.approx(1.25e-4)
    assert lrs[1800] == pytest.approx(6.25e-5)


def test_milestone_steps_override(monkeypatch, capsys):
    seen = []
    monkeypatch.setattr(train_mod, "train", lambda cfg, out, resume, init: seen.append(cfg))
    mini = os.path.join(CONFIGS, "mini.yaml")
    train_mod.main(["--config", mini, "--out", "unused", "--steps", "21000",
                    "--milestone-steps", "5280", "7920", "13000", "17000"])
    assert train_mod.milestones(seen[0]) == [5280, 7920, 13000, 17000]
    for bad in (["0", "10"], ["10", "5"], ["10", "10"], ["10", "21001"]):
        with pytest.raises(SystemExit):
            train_mod.main(["--config", mini, "--out", "unused", "--steps", "21000",
                            "--milestone-steps", *bad])
        assert "--milestone-steps" in capsys.readouterr().err


def test_set_overrides_one_key(monkeypatch, capsys):
    seen = []
    monkeypatch.setattr(train_mod, "train", lambda cfg, out, resume, init: seen.append(cfg))
    mini = os.path.join(CONFIGS, "mini.yaml")
    train_mod.main(["--config", mini, "--out", "unused", "--set", "train.mask_pairs_per_query=2",
                    "--set", "data.fov_focus_deg=[80, 100]"])
    assert seen[0]["train"]["mask_pairs_per_query"] == 2
    assert seen[0]["data"]["fov_focus_deg"] == [80, 100]
    assert seen[0]["train"]["batch_size"] == 8  # the rest stays
    for bad in ("train.nope=1", "mask_pairs_per_query=2", "train.lr", "model.x=1"):
        with pytest.raises(SystemExit):
            train_mod.main(["--config", mini, "--out", "unused", "--set", bad])
        assert "--set" in capsys.readouterr().err


def test_device_override_and_errors(monkeypatch, capsys):
    seen = []
    monkeypatch.setattr(train_mod, "train", lambda cfg, out, resume, init: seen.append(cfg))
    mini = os.path.join(CONFIGS, "mini.yaml")
    train_mod.main(["--config", mini, "--out", "unused"])
    train_mod.main(["--config", mini, "--out", "unused", "--device", "cpu"])
    assert [c["train"]["device"] for c in seen] == ["cpu", "cpu"]
    assert train_mod.training_device("cpu") == torch.device("cpu")
    bad = ["tpu", "meta", "cuda:x"] + ([] if torch.cuda.is_available() else ["cuda", "cuda:1"])
    for name in bad:
        with pytest.raises(ValueError, match=f"train.device '{name}'"):
            train_mod.training_device(name)
        with pytest.raises(SystemExit):
            train_mod.main(["--config", mini, "--out", "unused", "--device", name])
        assert "train.device" in capsys.readouterr().err
    assert len(seen) == 2


def test_to_device_moves_tensors_only():
    b = {"query": torch.zeros(2, 3), "panos_per_query": 5}
    moved = train_mod.to_device(b, torch.device("cpu"))
    assert moved["panos_per_query"] == 5 and moved["query"].device.type == "cpu"


def test_save_config_reports_changes(tmp_path):
    cfg = {"model": "mini", "train": {"steps": 2, "milestones": [0.5]}}
    assert train_mod.save_config(str(tmp_path), cfg) == []
    assert train_mod.save_config(str(tmp_path), cfg) == []
    cfg["train"]["steps"] = 3
    assert train_mod.save_config(str(tmp_path), cfg) == ["train.steps 2 -> 3"]
    assert "steps: 3" in (tmp_path / "config.yaml").read_text()


def test_augmentation_keeps_shape_and_range_and_normalisation():
    torch.manual_seed(0)
    x = torch.rand(6, 3, 32, 32)
    y = data_mod.QueryAugmentation(True)(x)
    assert y.shape == x.shape
    assert float(y.min()) >= 0.0 and float(y.max()) <= 1.0
    assert torch.equal(data_mod.QueryAugmentation(False)(x), x)
    n = data_mod.normalise_query(torch.full((1, 3, 2, 2), 0.485))
    assert float(n[0, 0].abs().max()) < 1e-6
    assert float(n[0, 1, 0, 0]) == pytest.approx((0.485 - 0.456) / 0.224, rel=1e-5)


def test_augmentation_changes_some_images():
    torch.manual_seed(1)
    x = torch.rand(40, 3, 16, 16)
    y = data_mod.QueryAugmentation(True)(x)
    changed = [(not torch.allclose(a, b)) for a, b in zip(x, y)]
    # P(no transform) = 0.67^3 * 0.8 ~ 0.24: most, but not all, images change.
    assert 10 < sum(changed) < 40


def test_quaternion_angle():
    a = np.zeros((1, 3))
    b = np.array([[0.0, 0.0, np.radians(15.0)]])  # half angle 15 deg -> rotation 30 deg
    assert train_mod.quaternion_angle_deg(a, b)[0] == pytest.approx(30.0, abs=1e-6)
    assert train_mod.quaternion_angle_deg(b, b)[0] == pytest.approx(0.0, abs=1e-4)


def test_better_prefers_recall_then_error():
    a = {"recall_1m": 0.5, "median_t_all_m": 2.0}
    b = {"recall_1m": 0.4, "median_t_all_m": 0.1}
    assert train_mod.better(a, b) and not train_mod.better(b, a)
    assert train_mod.better(a, None)
    c = {"recall_1m": 0.5, "median_t_all_m": 1.0}
    assert train_mod.better(c, a)


def test_photo_augmentation_is_a_camera_pipeline_in_range():
    torch.manual_seed(2)
    x = torch.rand(40, 3, 16, 16) * 0.8 + 0.1
    plain = data_mod.QueryAugmentation(True)
    photo = data_mod.QueryAugmentation(True, photo=True)
    torch.manual_seed(3)
    a = plain(x)
    torch.manual_seed(3)
    b = photo(x)
    assert b.shape == x.shape and b.dtype == x.dtype
    assert float(b.min()) >= 0.0 and float(b.max()) <= 1.0
    assert not torch.equal(a, b)
    # P(no camera step) = 0.7^5 ~ 0.17: most images change beyond the reference's transform.
    torch.manual_seed(4)
    changed = sum(not torch.allclose(im, photo.camera(im)) for im in x)
    assert 25 < changed < 40
    assert torch.equal(data_mod.QueryAugmentation(False, photo=True)(x), x)


def test_photo_augmentation_vignetting_darkens_the_corners():
    aug = data_mod.QueryAugmentation(True, photo=True)
    torch.manual_seed(0)
    im = torch.full((3, 32, 32), 0.5)
    darker = 0
    for _ in range(30):
        out = aug.camera(im)
        darker += float(out[:, 0, 0].mean()) < float(out[:, 16, 16].mean()) - 0.02
    assert darker > 3  # vignetting (p = 0.3) shows up in some of 30 draws
