"""Training losses of SPVLoc (official section 4).

The focal and box-regression losses follow the RetinaNet implementation the reference adapted
(yhenon/pytorch-retinanet): per sample, IoU of every anchor with the GT boxes; IoU < 0.4 is
negative, IoU >= 0.5 positive (one-hot on the GT label), in between ignored.
"""

from __future__ import annotations

from typing import Dict, Mapping, Optional, Tuple

import torch
import torch.nn.functional as F
from torch import nn

from .anchors import box_iou, encode_boxes, generate_anchors

FOCAL_ALPHA = 0.25
FOCAL_GAMMA = 2.0
IOU_NEGATIVE = 0.4  # IoU below: negative
IOU_POSITIVE = 0.5  # IoU at or above: positive
SMOOTH_L1_BETA = 1.0 / 9.0

#: The reference's learned loss weights, in state-dict order.
LOSS_WEIGHT_NAMES = (
    "sax",
    "sax_2",
    "sax_3",
    "saq",
    "sa_l2",
    "sa_classification",
    "sa_regression",
    "sa_mask",
    "sa_decode_layout",
    "sa_decode_semantics",
)

#: Loss term -> its weight parameter. sax, sax_3 and sa_l2 weigh losses that are identically 0.
TERM_WEIGHTS = {
    "classification": "sa_classification",
    "regression": "sa_regression",
    "mask": "sa_mask",
    "translation": "sax_2",
    "rotation": "saq",
    "decode_layout": "sa_decode_layout",
    "decode_semantics": "sa_decode_semantics",
}
_BARE_WEIGHTS = ("sax", "sax_3", "sa_l2")
_ADDED_WHEN_NONZERO = ("decode_layout", "decode_semantics")


def _focal_elements(x: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """alpha_t (1 - p_t)^gamma BCE per element of fp32 logits x; targets 1, 0 or -1 (ignored)."""
    p = torch.sigmoid(x)
    alpha = torch.where(targets == 1.0, FOCAL_ALPHA, 1.0 - FOCAL_ALPHA)
    weight = alpha * torch.where(targets == 1.0, 1.0 - p, p) ** FOCAL_GAMMA
    bce = -(targets * F.logsigmoid(x) + (1.0 - targets) * F.logsigmoid(-x))
    return torch.where(targets != -1.0, weight * bce, torch.zeros_like(bce))


def focal_loss(
    cls_logits: torch.Tensor,
    reg: torch.Tensor,
    anchors: torch.Tensor,
    annotations: torch.Tensor,
) -> Tuple[torch.Tensor, torch.Tensor]:
    """RetinaNet focal loss and box regression loss, each averaged over the batch.

    cls_logits (P, N, C) class logits (before the sigmoid); reg (P, N, 4) raw deltas; anchors
    (N, 4); annotations (P, M, 5) rows (x1, y1, x2, y2, label), label -1 marks padding.
    Classification: sum over anchors and classes of alpha_t (1 - p_t)^gamma BCE, divided by
    max(#positives, 1). Regression: smooth-L1 (beta 1/9) on the positives' encoded targets,
    averaged over elements; 0 for a sample without positives.

    Computed from logits in fp32 (log p = logsigmoid(x)). The reference clamps the sigmoid's
    output to [1e-4, 1 - 1e-4] instead, which passes no gradient beyond |logit| 9.2 (and,
    under bf16 autocast, beyond 6.24, where the bf16 sigmoid is exactly 1): confidently wrong
    anchors were never pushed down. Within that range the values are the reference's.
    """
    cls_losses, reg_losses = [], []
    for j in range(cls_logits.shape[0]):
        x = cls_logits[j].float()
        ann = annotations[j]
        ann = ann[ann[:, 4] != -1]
        targets = torch.zeros_like(x)
        positive = torch.zeros(x.shape[0], dtype=torch.bool, device=x.device)
        if ann.shape[0] > 0:
            iou_max, iou_arg = box_iou(anchors, ann[:, :4]).max(dim=1)
            assigned = ann[iou_arg]
            targets = torch.full_like(x, -1.0)
            targets[iou_max < IOU_NEGATIVE] = 0.0
            positive = iou_max >= IOU_POSITIVE
            targets[positive] = 0.0
            targets[positive, assigned[positive, 4].long()] = 1.0
        loss = _focal_elements(x, targets)
        num_pos = positive.sum().to(x.dtype)
        cls_losses.append(loss.sum() / torch.clamp(num_pos, min=1.0))
        if positive.any():
            t = encode_boxes(anchors[positive], assigned[positive, :4])
            diff = torch.abs(t - reg[j][positive])
            smooth = torch.where(
                diff <= SMOOTH_L1_BETA,
                0.5 * diff * diff / SMOOTH_L1_BETA,
                diff - 0.5 * SMOOTH_L1_BETA,
            )
            reg_losses.append(smooth.mean())
        else:
            reg_losses.append(reg.new_zeros(()))
    return torch.stack(cls_losses).mean(), torch.stack(reg_losses).mean()


def negatives_loss(neg_cls_logits: torch.Tensor) -> torch.Tensor:
    """Focal loss of extra (query, panorama of another room) pairs, mean over the pairs: every
    anchor is negative, as for the reference's empty viewport (focal_loss of a (0,0,0,0) box
    with label 0); the trainer's wrong-room negatives. 0 without pairs."""
    x = neg_cls_logits.float()
    if x.shape[0] == 0:
        return x.sum()
    return _focal_elements(x, torch.zeros_like(x)).sum(dim=(1, 2)).mean()


def retrieval_scores(cls_logits: torch.Tensor) -> torch.Tensor:
    """Per pair, the max over anchors of the class-1 logit (the retrieval score before the
    sigmoid, which is monotonic): (P, N, 2) -> (P,)."""
    return cls_logits[..., 1].float().amax(dim=1)


def ranking_loss(scores: torch.Tensor, query_index: torch.Tensor, positive: torch.Tensor,
                 num_queries: int, temperature: float = 1.0) -> torch.Tensor:
    """InfoNCE over each query's panoramas, as the test ranks them: per query,
    -log(sum over its positive pairs of exp(s / T) / sum over all its pairs of exp(s / T)),
    mean over the queries with at least one positive (0 without any).

    scores (P,) retrieval scores; query_index (P,) long, the query of each pair; positive (P,)
    bool, the pairs whose panorama sees the query's viewport.
    """
    s = scores.float() / temperature
    member = query_index[None, :] == torch.arange(num_queries, device=s.device)[:, None]
    pos = member & positive[None, :]
    has = pos.any(dim=1)
    if not bool(has.any()):
        return s.sum() * 0.0
    logits = s[None, :].expand(num_queries, -1)
    everything = logits.masked_fill(~member, float("-inf")).logsumexp(dim=1)
    positives = logits.masked_fill(~pos, float("-inf")).logsumexp(dim=1)
    return (everything - positives)[has].mean()


def mask_loss(mask_logits: torch.Tensor, gt_mask: torch.Tensor) -> torch.Tensor:
    """BCE-with-logits (mean) between (P, 1, H, W) or (P, H, W) logits and a binary mask."""
    return F.binary_cross_entropy_with_logits(
        mask_logits.reshape(gt_mask.shape), gt_mask.to(mask_logits.dtype)
    )


def _resize_nearest(target: torch.Tensor, size) -> torch.Tensor:
    """(B, C, h, w) decoder targets at the decoder resolution (nearest; no-op at equal size)."""
    if tuple(target.shape[-2:]) == tuple(size):
        return target
    return F.interpolate(target.float(), size=tuple(size), mode="nearest")


def normals_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """1 - mean over batch and pixels of (cos_sim(pred, target) + 1) / 2, cosine over channels.

    pred (B, 3, H, W); target (B, 3, h, w), resized nearest to (H, W) as in the reference.
    """
    target = _resize_nearest(target, pred.shape[-2:])
    return 1.0 - ((F.cosine_similarity(pred, target, dim=1) + 1.0) / 2.0).mean()


def semantics_loss(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Cross-entropy (mean) of (B, K, H, W) logits against (B, h, w) class ids.

    Targets are resized to the logits' resolution with nearest interpolation (a no-op when the
    sizes agree, as in the reference).
    """
    target = _resize_nearest(target[:, None], logits.shape[-2:])[:, 0]
    return F.cross_entropy(logits, target.long())


def pose_losses(
    delta_t: torch.Tensor,
    log_q: torch.Tensor,
    gt_delta_t: torch.Tensor,
    gt_log_q: torch.Tensor,
    near: torch.Tensor,
) -> Tuple[torch.Tensor, torch.Tensor]:
    """L1 (mean) on translation (metres) and on the absolute log-quaternion, near samples only.

    Far samples enter the focal and mask losses but not the pose losses. Without any near
    sample both are 0.
    """
    if not bool(near.any()):
        zero = delta_t.sum() * 0.0
        return zero, zero
    return F.l1_loss(delta_t[near], gt_delta_t[near]), F.l1_loss(log_q[near], gt_log_q[near])


def spvloc_losses(
    cls_logits: torch.Tensor,
    reg: torch.Tensor,
    mask_logits: torch.Tensor,
    delta_t: torch.Tensor,
    log_q: torch.Tensor,
    layout: Optional[torch.Tensor],
    gt_box: torch.Tensor,
    gt_label: torch.Tensor,
    gt_mask: torch.Tensor,
    gt_delta_t: torch.Tensor,
    near: torch.Tensor,
    gt_log_q: torch.Tensor,
    gt_normal: Optional[torch.Tensor] = None,
    gt_semantic: Optional[torch.Tensor] = None,
    anchors: Optional[torch.Tensor] = None,
) -> Dict[str, torch.Tensor]:
    """All loss terms of one batch of P (query, panorama) pairs, keyed as TERM_WEIGHTS.

    cls_logits (P, N, 2) class logits; gt_box (P, 4) pano pixels (x2 may exceed 256 across the seam), gt_label (P,) 1 for a
    non-empty viewport and 0 for the empty box; gt_mask (P, H, W); gt_delta_t (P, 3) metres;
    near (P,) bool; gt_log_q (P, 3) the query's absolute log-quaternion repeated per pair.
    layout (B, 9, S, S) with gt_normal (B, 3, S, S) and gt_semantic (B, S, S) adds the query
    decoder terms; layout None leaves them out. anchors default to the reference 8x18 grid.
    """
    if anchors is None:
        anchors = generate_anchors().to(cls_logits.device)
    annotations = torch.cat([gt_box.float(), gt_label.float()[:, None]], dim=1)
    terms: Dict[str, torch.Tensor] = {}
    cls_loss, reg_loss = focal_loss(cls_logits, reg, anchors, annotations[:, None])
    terms["classification"], terms["regression"] = cls_loss, reg_loss
    terms["mask"] = mask_loss(mask_logits, gt_mask)
    terms["translation"], terms["rotation"] = pose_losses(
        delta_t, log_q, gt_delta_t, gt_log_q, near.bool()
    )
    if layout is not None:
        if gt_normal is None or gt_semantic is None:
            raise ValueError("layout given without gt_normal and gt_semantic")
        terms["decode_layout"] = normals_loss(layout[:, :3], gt_normal)
        terms["decode_semantics"] = semantics_loss(layout[:, 3:], gt_semantic)
    return terms


def extension_total(criterion: "MultiLossCriterion", terms: Mapping[str, torch.Tensor],
                    negative_weight: float, ranking_weight: float) -> torch.Tensor:
    """The trainer's terms beyond the reference, added to criterion(reference terms):
    negative_weight * exp(-s_classification) * negatives (they are classification pairs, so
    they share its learned weight) + ranking_weight * ranking. Missing terms add 0."""
    total = criterion.sa_classification.new_zeros(())
    if "negatives" in terms and negative_weight:
        s = criterion.sa_classification.reshape(())
        total = total + negative_weight * torch.exp(-s) * terms["negatives"]
    if "ranking" in terms and ranking_weight:
        total = total + ranking_weight * terms["ranking"]
    return total


class MultiLossCriterion(nn.Module):
    """Kendall-style learned weighting: 10 scalar log-variances s, all starting at 0.

    total = sum over terms of exp(-s) L + s, plus the bare sax + sax_3 + sa_l2 (their losses are
    identically 0 in the reference); the decode terms are added only when non-zero.
    """

    def __init__(self):
        super().__init__()
        for name in LOSS_WEIGHT_NAMES:
            setattr(self, name, nn.Parameter(torch.zeros(1)))

    def forward(self, terms: Mapping[str, torch.Tensor]) -> torch.Tensor:
        unknown = sorted(set(terms) - set(TERM_WEIGHTS))
        if unknown:
            raise ValueError(f"unknown loss terms {unknown}; expected {sorted(TERM_WEIGHTS)}")
        total = sum(getattr(self, name) for name in _BARE_WEIGHTS)
        for term, name in TERM_WEIGHTS.items():
            if term not in terms:
                continue
            loss = terms[term]
            if term in _ADDED_WHEN_NONZERO and float(loss.detach()) == 0.0:
                continue
            s = getattr(self, name)
            total = total + torch.exp(-s) * loss + s
        return total.reshape(())
