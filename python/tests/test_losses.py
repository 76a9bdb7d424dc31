"""Losses of official section 4 against values computed by hand on tiny inputs."""

import math

import pytest
import torch

from spvloc_train.losses import (
    LOSS_WEIGHT_NAMES,
    MultiLossCriterion,
    extension_total,
    focal_loss,
    mask_loss,
    negatives_loss,
    normals_loss,
    pose_losses,
    ranking_loss,
    retrieval_scores,
    semantics_loss,
    spvloc_losses,
)
from spvloc_train.model import build_model

# IoU with the GT box [0, 0, 10, 10]: 1 (pos), 0.5 (pos, boundary), 1/3 (neg), 0.4545 (ignored), 0.
ANCHORS = torch.tensor([
    [0.0, 0.0, 10.0, 10.0],
    [0.0, 0.0, 10.0, 20.0],
    [5.0, 0.0, 15.0, 10.0],
    [0.0, 0.0, 10.0, 22.0],
    [50.0, 50.0, 60.0, 60.0],
])  # fmt: skip
PROBS = torch.tensor([[0.2, 0.7], [0.1, 0.4], [0.3, 0.6], [0.9, 0.9], [1e-3, 1e-5]])
LOGITS = torch.logit(PROBS.double()).float()  # the losses take logits


def _neg(p):  # a negative target: alpha 0.75, weight p^2, BCE -log(1-p)
    return 0.75 * p * p * -math.log(1 - p)


def _pos(p):  # a positive target: alpha 0.25, weight (1-p)^2, BCE -log p
    return 0.25 * (1 - p) ** 2 * -math.log(p)


def _smooth(d):
    d = abs(d)
    return 4.5 * d * d if d <= 1 / 9 else d - 0.5 / 9


def test_focal_and_regression_by_hand():
    reg = torch.zeros(2, 5, 4)
    reg[0, 0] = torch.tensor([0.05, 0.0, 0.0, 0.5])
    reg[0, 1] = torch.tensor([0.0, -2.5, 0.1, math.log(0.5) / 0.2 + 0.05])
    reg[0, 3] = 100.0  # ignored anchor: no regression, no classification
    ann = torch.tensor([[[0.0, 0.0, 10.0, 10.0, 1.0]], [[0.0, 0.0, 0.0, 0.0, 0.0]]])
    cls_loss, reg_loss = focal_loss(LOGITS.expand(2, 5, 2), reg, ANCHORS, ann)

    p = PROBS.tolist()
    sample0 = (_neg(p[0][0]) + _pos(p[0][1]) + _neg(p[1][0]) + _pos(p[1][1])
               + _neg(p[2][0]) + _neg(p[2][1]) + _neg(p[4][0]) + _neg(p[4][1])) / 2  # fmt: skip
    sample1 = sum(_neg(v) for row in p for v in row) / 1  # empty box: all negative
    assert cls_loss.item() == pytest.approx((sample0 + sample1) / 2, rel=1e-5)

    # Anchor 1 [0,0,10,20] -> GT: dy = (5 - 10) / 20 / 0.1 = -2.5, dh = log(10 / 20) / 0.2.
    dh = math.log(0.5) / 0.2
    diffs = [0.05, 0, 0, 0.5] + [0, 0, 0.1, abs(dh - (reg[0, 1, 3].item()))]
    sample0_reg = sum(_smooth(d) for d in diffs) / 8
    assert reg_loss.item() == pytest.approx((sample0_reg + 0.0) / 2, rel=1e-5)


def test_padding_rows_and_gt_width_clamp():
    anchors = torch.tensor([[0.0, 0.0, 0.5, 10.0], [20.0, 20.0, 30.0, 30.0]])
    logits = torch.zeros(1, 2, 2)  # p = 0.5
    reg = torch.zeros(1, 2, 4)
    ann = torch.tensor([[[0.0, 0.0, 0.5, 10.0, 1.0], [-1.0, -1.0, -1.0, -1.0, -1.0]]])
    cls_loss, reg_loss = focal_loss(logits, reg, anchors, ann)
    assert cls_loss.item() == pytest.approx(_neg(0.5) + _pos(0.5) + 2 * _neg(0.5), rel=1e-5)
    # Width 0.5 is clamped to 1 in the log term only: dw = log(1 / 0.5) / 0.2; the centre offset
    # uses the raw width and is 0.
    assert reg_loss.item() == pytest.approx(_smooth(math.log(2) / 0.2) / 4, rel=1e-5)


def test_confident_wrong_anchor_keeps_its_gradient():
    # A negative anchor at logits 7 and 12: the reference's clamped sigmoid (and bf16, where
    # sigmoid(x >= 6.24) is exactly 1) gave no gradient there; from logits it pushes down.
    for value in (7.0, 12.0):
        for dtype in (torch.float32, torch.bfloat16):
            x = torch.full((1, 1, 2), value, dtype=dtype, requires_grad=True)
            ann = torch.tensor([[[0.0, 0.0, 0.0, 0.0, 0.0]]])  # empty viewport: all negative
            cls_loss, _ = focal_loss(x, torch.zeros(1, 1, 4), ANCHORS[:1], ann)
            cls_loss.backward()
            assert torch.isfinite(cls_loss) and cls_loss.item() > 0
            assert (x.grad > 0.5).all(), (value, dtype, x.grad)
            assert cls_loss.item() == pytest.approx(2 * 0.75 * value, rel=0.02)  # ~ -log(1-p)


def test_negatives_loss_equals_focal_loss_of_an_empty_viewport():
    torch.manual_seed(0)
    x = 3 * torch.randn(3, 5, 2)
    empty = torch.zeros(3, 1, 5)
    ref, _ = focal_loss(x, torch.zeros(3, 5, 4), ANCHORS, empty)
    assert negatives_loss(x).item() == pytest.approx(ref.item(), rel=1e-6)
    assert negatives_loss(torch.zeros(0, 5, 2)).item() == 0.0


def test_ranking_loss_by_hand():
    x = torch.zeros(5, 4, 2)
    x[:, :, 1] = torch.tensor([[1.0], [2.0], [0.5], [-1.0], [3.0]]) * torch.tensor([1, 0, 0, 0])
    scores = retrieval_scores(x)  # max over anchors of the class-1 logit
    assert scores.tolist() == [1.0, 2.0, 0.5, 0.0, 3.0]
    query = torch.tensor([0, 0, 0, 1, 1])
    positive = torch.tensor([True, False, True, False, False])  # query 1: no positive
    loss = ranking_loss(scores, query, positive, 2, temperature=0.5)
    e = [math.exp(v / 0.5) for v in (1.0, 2.0, 0.5)]
    assert loss.item() == pytest.approx(-math.log((e[0] + e[2]) / sum(e)), rel=1e-6)
    assert ranking_loss(scores, query, torch.zeros(5, dtype=torch.bool), 2).item() == 0.0
    scores.requires_grad_(True)
    ranking_loss(scores, query, positive, 2).backward()
    assert scores.grad[1] > 0 and scores.grad[0] < 0 and scores.grad[3:].abs().sum() == 0


def test_extension_terms_share_the_classification_weight():
    crit = MultiLossCriterion()
    with torch.no_grad():
        crit.sa_classification.fill_(math.log(2.0))
    terms = {"negatives": torch.tensor(0.4), "ranking": torch.tensor(1.5)}
    total = extension_total(crit, terms, negative_weight=2.0, ranking_weight=0.5)
    assert total.item() == pytest.approx(2.0 * 0.5 * 0.4 + 0.5 * 1.5, rel=1e-6)
    assert extension_total(crit, terms, 0.0, 0.0).item() == 0.0
    assert extension_total(crit, {}, 1.0, 1.0).item() == 0.0


def test_mask_loss_by_hand():
    logits = torch.tensor([[[[0.0, 2.0], [-1.0, 3.0]]]])
    gt = torch.tensor([[[1.0, 0.0], [0.0, 1.0]]])
    want = (math.log(2) + math.log(1 + math.e**2) + math.log(1 + math.e**-1)
            + math.log(1 + math.e**-3)) / 4  # fmt: skip
    assert mask_loss(logits, gt).item() == pytest.approx(want, rel=1e-6)


def test_normals_loss_by_hand():
    pred = torch.tensor([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0], [0.0, 0.0, 0.0]]).reshape(1, 3, 1, 3)
    target = torch.tensor([[2.0, 0.0, 1.0], [0.0, -1.0, 0.0], [0.0, 0.0, 0.0]]).reshape(1, 3, 1, 3)
    cos45 = math.sqrt(0.5)
    want = 1 - ((1 + 1) / 2 + (-1 + 1) / 2 + (cos45 + 1) / 2) / 3
    assert normals_loss(pred, target).item() == pytest.approx(want, rel=1e-6)
    # A 2x6 target is resized (nearest) to the 1x3 prediction: row 0, columns 0, 2, 4.
    big = target.repeat_interleave(2, dim=3)
    big = torch.cat([big, -big], dim=2)
    assert normals_loss(pred, big).item() == pytest.approx(want, rel=1e-6)


def test_semantics_loss_by_hand_and_nearest_resize():
    logits = torch.zeros(1, 6, 1, 2)
    logits[0, 3, 0, 0] = 2.0
    logits[0, 1, 0, 1] = -1.0
    target = torch.tensor([[[3, 1]]])
    lse0 = math.log(5 + math.e**2)
    lse1 = math.log(5 + math.e**-1)
    want = ((lse0 - 2.0) + (lse1 + 1.0)) / 2
    assert semantics_loss(logits, target).item() == pytest.approx(want, rel=1e-6)
    # A 2x4 target is resized (nearest) to the 1x2 logits: picks columns 0 and 2 of row 0.
    big = torch.tensor([[[3, 0, 1, 0], [5, 5, 5, 5]]])
    assert semantics_loss(logits, big).item() == pytest.approx(want, rel=1e-6)


def test_pose_losses_near_only():
    dt = torch.tensor([[1.0, 2.0, 3.0], [100.0, 100.0, 100.0], [0.0, 0.0, 0.5]])
    gt = torch.tensor([[1.5, 2.0, 2.0], [0.0, 0.0, 0.0], [0.0, -1.0, 0.5]])
    lq = torch.tensor([[0.1, 0.0, 0.0], [9.0, 9.0, 9.0], [0.0, 0.2, 0.0]])
    gq = torch.zeros(3, 3)
    near = torch.tensor([True, False, True])
    t, r = pose_losses(dt, lq, gt, gq, near)
    assert t.item() == pytest.approx((0.5 + 0 + 1 + 0 + 1 + 0) / 6)
    assert r.item() == pytest.approx((0.1 + 0.2) / 6)
    t0, r0 = pose_losses(dt, lq, gt, gq, torch.zeros(3, dtype=torch.bool))
    assert t0.item() == 0 and r0.item() == 0


def test_learned_weighting():
    crit = MultiLossCriterion()
    assert [n for n, _ in crit.named_parameters()] == list(LOSS_WEIGHT_NAMES)
    assert all(p.item() == 0 and p.shape == (1,) for p in crit.parameters())
    terms = {"classification": torch.tensor(2.0), "regression": torch.tensor(1.0),
             "mask": torch.tensor(0.5), "translation": torch.tensor(0.3),
             "rotation": torch.tensor(0.2), "decode_layout": torch.tensor(0.0),
             "decode_semantics": torch.tensor(1.5)}  # fmt: skip
    assert crit(terms).item() == pytest.approx(5.5)
    values = {"sax": 0.1, "sax_2": 0.2, "sax_3": -0.3, "saq": 0.4, "sa_l2": 0.05,
              "sa_classification": 0.5, "sa_regression": -0.6, "sa_mask": 0.7,
              "sa_decode_layout": 0.8, "sa_decode_semantics": -0.9}  # fmt: skip
    with torch.no_grad():
        for k, v in values.items():
            getattr(crit, k).fill_(v)
    want = values["sax"] + values["sax_3"] + values["sa_l2"]
    for term, name in [("classification", "sa_classification"), ("regression", "sa_regression"),
                       ("mask", "sa_mask"), ("translation", "sax_2"), ("rotation", "saq"),
                       ("decode_semantics", "sa_decode_semantics")]:  # fmt: skip
        want += math.exp(-values[name]) * terms[term].item() + values[name]
    total = crit(terms)
    assert total.shape == () and total.item() == pytest.approx(want, rel=1e-6)
    total.backward()
    assert crit.sa_mask.grad.item() == pytest.approx(1 - math.exp(-0.7) * 0.5, rel=1e-6)
    assert crit.sax.grad.item() == 1.0
    assert crit.sa_decode_layout.grad is None  # zero decode loss: term left out
    with pytest.raises(ValueError, match="unknown loss terms"):
        crit({"focal": torch.tensor(1.0)})


def test_spvloc_losses_on_the_mini_model_backpropagate():
    torch.manual_seed(0)
    model = build_model("mini").train()
    q = torch.randn(2, 3, 128, 128)
    pano = torch.randint(0, 6, (4, 1, 128, 256)).float()
    index = torch.tensor([0, 0, 1, 1])
    out = model(q, pano, torch.tensor([1.0, 1.4]), index,
                negative_pairs=(torch.tensor([1, 0]), torch.tensor([0, 3])))
    assert out["neg_cls_logits"].shape == (2, 5040, 2)
    torch.testing.assert_close(torch.sigmoid(out["cls_logits"]), out["cls"])
    gt_box = torch.tensor([[10.0, 20.0, 90.0, 100.0], [0, 0, 0, 0], [200, 30, 300, 90], [0, 0, 0, 0]])
    terms = spvloc_losses(
        cls_logits=out["cls_logits"], reg=out["reg"], mask_logits=out["mask"],
        delta_t=out["delta_t"],
        log_q=out["log_q"], layout=out["layout"], gt_box=gt_box,
        gt_label=torch.tensor([1, 0, 1, 0]), gt_mask=(torch.rand(4, 128, 256) > 0.5).float(),
        gt_delta_t=torch.randn(4, 3), near=torch.tensor([True, False, True, False]),
        gt_log_q=torch.randn(2, 3).repeat_interleave(2, 0), gt_normal=torch.randn(2, 3, 128, 128),
        gt_semantic=torch.randint(0, 6, (2, 128, 128)), anchors=model.anchors,
    )  # fmt: skip
    assert set(terms) == {"classification", "regression", "mask", "translation", "rotation",
                          "decode_layout", "decode_semantics"}  # fmt: skip
    assert all(torch.isfinite(v) and v.shape == () for v in terms.values())
    assert terms["regression"].item() > 0  # both GT boxes overlap some anchor by IoU >= 0.5
    model.gnn_loss(terms).backward()
    assert model.bounding_box_decoder.regression.output.weight.grad.abs().sum() > 0
    assert model.layout_decoder.semantic_head[3].weight.grad.abs().sum() > 0
    assert model.gnn_loss.sa_classification.grad is not None
