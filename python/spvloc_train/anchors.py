"""Anchors and box coding of the SPVLoc RetinaNet-like heads (official section 3).

Boxes are (x1, y1, x2, y2) in panorama pixels (256 x 128). The anchor grid runs on the
R* map upsampled to 8 x 18 with stride 16, so it covers 288 px horizontally: boxes that cross
the 360-degree seam are represented with x2 > 256 (there is no wrap-around in the network).
"""

from __future__ import annotations

import numpy as np
import torch

#: Anchor configuration of the reference: one pyramid level (2^4 = stride 16).
ANCHOR_STRIDE = 16
ANCHOR_BASE_SIZE = 20
ANCHOR_RATIOS = (0.4, 0.6, 0.8, 1.0, 1.2)
ANCHOR_SCALES = (1, 2, 3, 4, 5, 6, 7)
NUM_ANCHORS = len(ANCHOR_RATIOS) * len(ANCHOR_SCALES)  # 35 per location

#: BBoxTransform's std (mean is 0): deltas are scaled by these before decoding.
BOX_STD = (0.1, 0.1, 0.2, 0.2)


def base_anchors() -> np.ndarray:
    """The 35 anchors of one location centred at the origin, float64 (35, 4).

    Anchor a has ratio r = ratios[a // 7] and scale s = scales[a % 7]; width 20 s / sqrt(r),
    height 20 s sqrt(r) (so r = h / w).
    """
    ratios = np.repeat(np.asarray(ANCHOR_RATIOS, dtype=np.float64), len(ANCHOR_SCALES))
    scales = np.tile(np.asarray(ANCHOR_SCALES, dtype=np.float64), len(ANCHOR_RATIOS))
    side = ANCHOR_BASE_SIZE * scales
    w = np.sqrt(side * side / ratios)
    h = w * ratios
    return np.stack([-0.5 * w, -0.5 * h, 0.5 * w, 0.5 * h], axis=1)


def generate_anchors(grid_h: int = 8, grid_w: int = 18) -> torch.Tensor:
    """All anchors of a grid_h x grid_w map, float32 (grid_h * grid_w * 35, 4).

    Order: location-major, row-major over (y, x), then the 35 anchors of a location, i.e.
    anchor index n = (y * grid_w + x) * 35 + a, matching the heads' channel layout.
    """
    cx = (np.arange(grid_w, dtype=np.float64) + 0.5) * ANCHOR_STRIDE
    cy = (np.arange(grid_h, dtype=np.float64) + 0.5) * ANCHOR_STRIDE
    sx, sy = np.meshgrid(cx, cy)
    shifts = np.stack([sx.ravel(), sy.ravel(), sx.ravel(), sy.ravel()], axis=1)
    anchors = shifts[:, None, :] + base_anchors()[None, :, :]
    return torch.from_numpy(anchors.reshape(-1, 4).astype(np.float32))


def _centre_size(boxes: torch.Tensor):
    w = boxes[..., 2] - boxes[..., 0]
    h = boxes[..., 3] - boxes[..., 1]
    return boxes[..., 0] + 0.5 * w, boxes[..., 1] + 0.5 * h, w, h


def decode_boxes(anchors: torch.Tensor, deltas: torch.Tensor) -> torch.Tensor:
    """BBoxTransform: apply raw regression deltas (..., N, 4) = (dx, dy, dw, dh) to anchors (N, 4).

    cx' = cx + 0.1 dx w, cy' = cy + 0.1 dy h, w' = w exp(0.2 dw), h' = h exp(0.2 dh).
    Returns (..., N, 4) boxes (x1, y1, x2, y2) in panorama pixels. No clipping (ClipBoxes is never
    called by the reference).
    """
    cx, cy, w, h = _centre_size(anchors)
    dx = deltas[..., 0] * BOX_STD[0]
    dy = deltas[..., 1] * BOX_STD[1]
    dw = deltas[..., 2] * BOX_STD[2]
    dh = deltas[..., 3] * BOX_STD[3]
    pcx = cx + dx * w
    pcy = cy + dy * h
    pw = torch.exp(dw) * w
    ph = torch.exp(dh) * h
    return torch.stack([pcx - 0.5 * pw, pcy - 0.5 * ph, pcx + 0.5 * pw, pcy + 0.5 * ph], dim=-1)


def encode_boxes(anchors: torch.Tensor, gt: torch.Tensor) -> torch.Tensor:
    """Regression targets of gt boxes (N, 4) for their anchors (N, 4), already divided by BOX_STD.

    ((gcx - acx) / aw, (gcy - acy) / ah, log(gw / aw), log(gh / ah)) / (0.1, 0.1, 0.2, 0.2); the
    GT centre uses the raw width, the log terms the width clamped to >= 1 (as the reference).
    """
    acx, acy, aw, ah = _centre_size(anchors)
    gcx, gcy, gw, gh = _centre_size(gt)
    gw = torch.clamp(gw, min=1.0)
    gh = torch.clamp(gh, min=1.0)
    t = torch.stack(
        [(gcx - acx) / aw, (gcy - acy) / ah, torch.log(gw / aw), torch.log(gh / ah)], dim=-1
    )
    return t / t.new_tensor(BOX_STD)


def box_iou(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """IoU matrix (N, M) of boxes a (N, 4) and b (M, 4), no +1 in widths, union clamped >= 1e-8."""
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    iw = torch.min(a[:, None, 2], b[None, :, 2]) - torch.max(a[:, None, 0], b[None, :, 0])
    ih = torch.min(a[:, None, 3], b[None, :, 3]) - torch.max(a[:, None, 1], b[None, :, 1])
    inter = torch.clamp(iw, min=0) * torch.clamp(ih, min=0)
    union = torch.clamp(area_a[:, None] + area_b[None, :] - inter, min=1e-8)
    return inter / union


__all__ = [
    "ANCHOR_STRIDE",
    "NUM_ANCHORS",
    "BOX_STD",
    "base_anchors",
    "generate_anchors",
    "decode_boxes",
    "encode_boxes",
    "box_iou",
]
