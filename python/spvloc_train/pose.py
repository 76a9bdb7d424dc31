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

    Shepperd's method: the largest of the four diagonal combinations picks the stable branch.
    """
    m = r.reshape(-1, 3, 3)
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    cand = torch.stack([tr, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], dim=1)
    pick = cand.argmax(dim=1)
    out = torch.empty(m.shape[0], 4, dtype=m.dtype, device=m.device)
    for i in range(m.shape[0]):
        a = m[i]
        k = int(pick[i])
        if k == 0:
            s = torch.sqrt(1 + tr[i]) * 2
            q = [0.25 * s, (a[2, 1] - a[1, 2]) / s, (a[0, 2] - a[2, 0]) / s, (a[1, 0] - a[0, 1]) / s]
        elif k == 1:
            s = torch.sqrt(1 + a[0, 0] - a[1, 1] - a[2, 2]) * 2
            q = [(a[2, 1] - a[1, 2]) / s, 0.25 * s, (a[0, 1] + a[1, 0]) / s, (a[0, 2] + a[2, 0]) / s]
        elif k == 2:
            s = torch.sqrt(1 + a[1, 1] - a[0, 0] - a[2, 2]) * 2
            q = [(a[0, 2] - a[2, 0]) / s, (a[0, 1] + a[1, 0]) / s, 0.25 * s, (a[1, 2] + a[2, 1]) / s]
        else:
            s = torch.sqrt(1 + a[2, 2] - a[0, 0] - a[1, 1]) * 2
            q = [(a[1, 0] - a[0, 1]) / s, (a[0, 2] + a[2, 0]) / s, (a[1, 2] + a[2, 1]) / s, 0.25 * s]
        out[i] = torch.stack(q)
    out = torch.where(out[:, :1] < 0, -out, out)
    return out.reshape(r.shape[:-2] + (4,))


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
