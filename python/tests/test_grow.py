"""spvloc_train.grow: a mini checkpoint grown into mini-deep (deeper) or mini-wide (a wider
correlation) computes the same outputs, into mini-q256 (a larger query) keeps every tensor;
each keeps Adam's moments for every copied parameter, its added parts train, and anything but
a growth is refused."""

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


#: What each growth's outputs may differ by: nothing where a block adds exact zeros; float
#: rounding where a widened convolution sums more (zero) terms in another order.
GROWTHS = [("mini-deep", 0.0), ("mini-wide", 1e-5)]


@pytest.mark.parametrize("config,tol", GROWTHS)
@pytest.mark.parametrize("mode", ["eval", "train"])
def test_grown_network_computes_the_same_outputs(config, tol, mode):
    ck, b = _trained_checkpoint()
    grown = grow_checkpoint(ck, config)
    assert grown["config"]["model"] == config and grown["step"] == 2
    mini, big = build_model("mini"), build_model(config)
    mini.load_state_dict(ck["model"])
    big.load_state_dict(grown["model"])
    assert sum(p.numel() for p in big.parameters()) > sum(p.numel() for p in mini.parameters())
    with torch.no_grad():  # train mode: BatchNorm normalises with the batch's statistics
        a = train_mod.forward_batch(getattr(mini, mode)(), b)
        d = train_mod.forward_batch(getattr(big, mode)(), b)
    assert set(d) == set(a)
    for key in a:
        torch.testing.assert_close(d[key], a[key], rtol=tol, atol=tol, msg=key)


@pytest.mark.parametrize("config", [c for c, _ in GROWTHS] + ["mini-q256"])
def test_grown_optimizer_keeps_the_moments_of_copied_parameters(config):
    ck, _ = _trained_checkpoint()
    grown = grow_checkpoint(ck, config)
    mini_names = [n for n, _ in build_model("mini").named_parameters()]
    big = build_model(config)
    state = grown["optimizer"]["state"]
    params = list(big.named_parameters())
    assert grown["optimizer"]["param_groups"][0]["params"] == list(range(len(params)))
    widened = 0
    for i, (name, param) in enumerate(params):
        if name in mini_names:
            old = ck["optimizer"]["state"][mini_names.index(name)]["exp_avg_sq"]
            assert state[i]["exp_avg_sq"].shape == param.shape
            lead = tuple(slice(0, n) for n in old.shape)
            torch.testing.assert_close(state[i]["exp_avg_sq"][lead], old)
            assert float(state[i]["exp_avg_sq"].sum()) == pytest.approx(float(old.sum()))
            widened += old.shape != param.shape
        else:
            assert i not in state  # a new block: Adam starts its state at the first step
    assert widened == (17 if config == "mini-wide" else 0)  # 13 correlation, 4 c1/n1
    # The grown checkpoint resumes: the optimizer accepts the state for the larger network.
    big.load_state_dict(grown["model"])
    torch.optim.Adam(big.parameters()).load_state_dict(grown["optimizer"])


def test_grown_blocks_train():
    """The identity blocks are not dead: their last BatchNorm gets a gradient at once."""
    ck, b = _trained_checkpoint()
    deep = build_model("mini-deep").train()
    deep.load_state_dict(grow_checkpoint(ck, "mini-deep")["model"])
    out = train_mod.forward_batch(deep, b)
    deep.gnn_loss(train_mod.batch_losses(deep, deep.gnn_loss, b, out, True)).backward()
    bn2 = deep.query_embedder.layers[1][1].bn2  # layer4, block 2
    assert float(bn2.weight.abs().max()) == 0 and float(bn2.weight.grad.abs().sum()) > 0


def test_widened_channels_train():
    """The added correlation channels are read at once: the zero weights from them into old
    channels (r1/r2/r3, f_conv) get a gradient at the first step."""
    ck, b = _trained_checkpoint()
    wide = build_model("mini-wide").train()
    wide.load_state_dict(grow_checkpoint(ck, "mini-wide")["model"])
    out = train_mod.forward_batch(wide, b)
    wide.gnn_loss(train_mod.batch_losses(wide, wide.gnn_loss, b, out, True)).backward()
    correlation = wide.bounding_box_decoder.correlation_model
    for conv in (correlation.r1_conv.conv, correlation.r3_conv.conv, correlation.f_conv1.conv):
        added = slice(64, 128)
        assert float(conv.weight[:32, added].abs().max()) == 0
        assert float(conv.weight.grad[:32, added].abs().sum()) > 0


def test_larger_query_keeps_every_tensor_and_trains_at_its_size():
    """mini-q256 is mini on 256² queries: the same tensors, copied bit for bit; a 256² batch
    trains it (every output at the new size, finite losses)."""
    ck, _ = _trained_checkpoint()
    grown = grow_checkpoint(ck, "mini-q256")
    assert grown["model"].keys() == ck["model"].keys()
    for key, value in ck["model"].items():
        assert torch.equal(grown["model"][key], value), key
    big = build_model("mini-q256").train()
    big.load_state_dict(grown["model"])
    b = data_mod.OnlineBatches(data_mod.DataConfig(), 256, 2, seed=5, augment=False).batch(0)
    assert b["query"].shape[-2:] == (256, 256)
    out = train_mod.forward_batch(big, b)
    assert out["layout"].shape[-2:] == (256, 256)
    loss = big.gnn_loss(train_mod.batch_losses(big, big.gnn_loss, b, out, True))
    assert torch.isfinite(loss)


def test_anything_but_a_growth_is_refused():
    with pytest.raises(ValueError, match="query_size 256 -> 128"):
        grow_state(build_model("mini-q256"), build_model("mini"))  # a smaller query
    with pytest.raises(ValueError, match="query_backbone"):
        grow_state(build_model("mini"), build_model("resnet18"))  # another query backbone
    with pytest.raises(ValueError, match="not a growth"):
        grow_state(build_model("mini"), build_model("paper"))  # another backbone
    with pytest.raises(ValueError, match="resnet_blocks"):
        grow_state(build_model("mini-deep"), build_model("mini"))
    with pytest.raises(ValueError, match="correlation_dim 128 -> 64"):
        grow_state(build_model("mini-wide"), build_model("mini"))
