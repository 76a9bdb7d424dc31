"""Training losses of SPVLoc (official section 4)."""

from __future__ import annotations

import torch
from torch import nn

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


class MultiLossCriterion(nn.Module):
    """Kendall-style learned weighting: 10 scalar log-variances s, all starting at 0."""

    def __init__(self):
        super().__init__()
        for name in LOSS_WEIGHT_NAMES:
            setattr(self, name, nn.Parameter(torch.zeros(1)))
