"""spvloc_train.grow: a mini checkpoint grown into mini-deep computes the same outputs, keeps
Adam's moments for every copied parameter, and anything but a growth is refused."""

import pytest
import torch

from spvloc_train import data as data_mod
from spvloc_train import train as train_mod
from spvloc_train.grow import grow_checkpoint, grow_state
from spvloc_train.model import build_model


def _trained_checkpoint():
    """A mini checkpoint after two optimiser steps (non-trivial BN statistics and moments)."""
    torch.manual_seed(0)
    model = build_model("mini").train()
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    b = data_mod.OnlineBatches(data_mod.DataConfig(), 128, 2, seed=5, augment=False).batch(0)
    for _ in range(2):
        out = train_mod.forward_batch(model, b)
        terms = train_mod.batch_losses(model, model.gnn_loss, b, out, True)
        opt.zero_grad()
        model.gnn_loss(terms).backward()
        opt.step()
    sched = torch.optim.lr_scheduler.MultiStepLR(opt, [10])
    cfg = train_mod.checked_config({"model": "mini"}, "test")
    return dict(model=model.state_dict(), optimizer=opt.state_dict(),
                scheduler=sched.state_dict(), step=2, best=None, config=cfg), b


def test_grown_network_computes_the_same_outputs():
    ck, b = _trained_checkpoint()
    grown = grow_checkpoint(ck, "mini-deep")
    assert grown["config"]["model"] == "mini-deep" and grown["step"] == 2
    mini, deep = build_model("mini"), build_model("mini-deep")
    mini.load_state_dict(ck["model"])
    deep.load_state_dict(grown["model"])
    assert sum(p.numel() for p in deep.parameters()) > sum(p.numel() for p in mini.parameters())
    with torch.no_grad():
        a = train_mod.forward_batch(mini.eval(), b)
        d = train_mod.forward_batch(deep.eval(), b)
    assert set(d) == set(a)
    for key in a:  # bit-identical: every new block adds exactly zero
        torch.testing.assert_close(d[key], a[key], rtol=0, atol=0, msg=key)


def test_grown_optimizer_keeps_the_moments_of_copied_parameters():
    ck, _ = _trained_checkpoint()
    grown = grow_checkpoint(ck, "mini-deep")
    mini_names = [n for n, _ in build_model("mini").named_parameters()]
    deep_names = [n for n, _ in build_model("mini-deep").named_parameters()]
    state = grown["optimizer"]["state"]
    assert grown["optimizer"]["param_groups"][0]["params"] == list(range(len(deep_names)))
    for i, name in enumerate(deep_names):
        if name in mini_names:
            old = ck["optimizer"]["state"][mini_names.index(name)]
            torch.testing.assert_close(state[i]["exp_avg_sq"], old["exp_avg_sq"])
        else:
            assert i not in state  # a new block: Adam starts its state at the first step
    # The grown checkpoint resumes: the optimizer accepts the state for the deeper network.
    deep = build_model("mini-deep")
    deep.load_state_dict(grown["model"])
    torch.optim.Adam(deep.parameters()).load_state_dict(grown["optimizer"])


def test_grown_blocks_train():
    """The identity blocks are not dead: their last BatchNorm gets a gradient at once."""
    ck, b = _trained_checkpoint()
    deep = build_model("mini-deep").train()
    deep.load_state_dict(grow_checkpoint(ck, "mini-deep")["model"])
    out = train_mod.forward_batch(deep, b)
    deep.gnn_loss(train_mod.batch_losses(deep, deep.gnn_loss, b, out, True)).backward()
    bn2 = deep.query_embedder.layers[1][1].bn2  # layer4, block 2
    assert float(bn2.weight.abs().max()) == 0 and float(bn2.weight.grad.abs().sum()) > 0


def test_anything_but_a_growth_is_refused():
    with pytest.raises(ValueError, match="shape"):
        grow_state(build_model("mini"), build_model("resnet18"))  # wider, not deeper
    with pytest.raises(ValueError, match="not a growth"):
        grow_state(build_model("mini"), build_model("paper"))  # another backbone
    with pytest.raises(ValueError, match="lacks"):
        grow_state(build_model("mini-deep"), build_model("mini"))
