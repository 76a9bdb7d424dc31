"""Pose parameterisation of the SPVLoc pose head (official section 6).

Translation: delta_t = t_query - t_pano in metres, world axes (panoramas are world-aligned).
Rotation: the absolute world-to-camera rotation R_w2c as a unit quaternion (w, x, y, z),
sign-normalised to w >= 0, predicted through its log map arccos(w) * v / |v| (half angle times
axis). R_w2c is the transpose of the OpenGL camera-to-world rotation [right, up, back].
"""

from __future__ import annotations

import torch


def quaternion_log(q_wxyz: torch.Tensor) -> torch.Tensor:
    """Log map (..., 4) -> (..., 3): arccos(w) * v / |v| after flipping the sign to w >= 0.

    The zero vector for v = 0. The quaternion must be unit length.
    """
    q = torch.where(q_wxyz[..., :1] < 0, -q_wxyz, q_wxyz)
    w = torch.clamp(q[..., 0], -1.0, 1.0)
    v = q[..., 1:]
    norm = torch.linalg.norm(v, dim=-1, keepdim=True)
    safe = torch.where(norm > 0, norm, torch.ones_like(norm))
    return torch.where(norm > 0, torch.acos(w)[..., None] * v / safe, torch.zeros_like(v))


def quaternion_exp(log_q: torch.Tensor) -> torch.Tensor:
    """Exp map (..., 3) -> unit quaternion (..., 4) = (cos t, sin t * l / t), t = |l|, w >= 0."""
    theta = torch.linalg.norm(log_q, dim=-1, keepdim=True)
    q = torch.cat([torch.cos(theta), torch.sinc(theta / torch.pi) * log_q], dim=-1)
    return torch.where(q[..., :1] < 0, -q, q)


def quaternion_to_matrix(q_wxyz: torch.Tensor) -> torch.Tensor:
    """Hamilton unit quaternion (..., 4), w first, to a rotation matrix (..., 3, 3)."""
    w, x, y, z = q_wxyz.unbind(-1)
    rows = [
        1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
        2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
        2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
    ]  # fmt: skip
    return torch.stack(rows, dim=-1).reshape(q_wxyz.shape[:-1] + (3, 3))


def matrix_to_quaternion(r: torch.Tensor) -> torch.Tensor:
    """Rotation matrix (..., 3, 3) to a unit quaternion (..., 4), w first, w >= 0.

    Shepperd's method: of the four algebraically equal forms, the one with the largest
    denominator (1 + tr, or 1 + 2 r_ii - tr) is numerically stable and is taken.
    """
    m = r.reshape(-1, 3, 3)
    m00, m11, m22 = m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]
    t = torch.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22,
                     1 - m00 + m11 - m22, 1 - m00 - m11 + m22], dim=1)  # fmt: skip
    a = m[:, 2, 1] - m[:, 1, 2]
    b = m[:, 0, 2] - m[:, 2, 0]
    c = m[:, 1, 0] - m[:, 0, 1]
    xy = m[:, 0, 1] + m[:, 1, 0]
    xz = m[:, 0, 2] + m[:, 2, 0]
    yz = m[:, 1, 2] + m[:, 2, 1]
    cand = torch.stack([
        torch.stack([t[:, 0], a, b, c], dim=1),
        torch.stack([a, t[:, 1], xy, xz], dim=1),
        torch.stack([b, xy, t[:, 2], yz], dim=1),
        torch.stack([c, xz, yz, t[:, 3]], dim=1),
    ], dim=1) / (2 * torch.sqrt(torch.clamp(t, min=1e-12)))[:, :, None]  # fmt: skip
    q = cand[torch.arange(m.shape[0], device=m.device), t.argmax(dim=1)]
    q = torch.where(q[:, :1] < 0, -q, q)
    return q.reshape(r.shape[:-2] + (4,))


def decode_pose(pano_position_m: torch.Tensor, delta_t_m: torch.Tensor, log_q: torch.Tensor):
    """Absolute pose from the pose head: (position_m (..., 3), q_w2c_wxyz (..., 4)).

    position = pano position + delta_t (metres, world axes); the rotation is absolute.
    """
    return pano_position_m + delta_t_m, quaternion_exp(log_q)


__all__ = [
    "quaternion_log",
    "quaternion_exp",
    "quaternion_to_matrix",
    "matrix_to_quaternion",
    "decode_pose",
]
