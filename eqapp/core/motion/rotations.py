"""Rotation maths shared by every room of the core: Euler angles, matrices, rotation vectors.

Glossary: R rotation matrices (..., 3, 3); v rotation vectors (..., 3), radians; an *order*
such as "ZYX" names intrinsic axes, R = Rz·Ry·Rx, as BVH composes its channels.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def axis_angle_matrices(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations by ``angle`` (...) radians about unit ``axis`` (..., 3)."""
    axis = np.broadcast_to(axis, (*np.shape(angle), 3))
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    c, s = np.cos(angle), np.sin(angle)
    C = 1.0 - c
    R = np.empty((*np.shape(angle), 3, 3))
    R[..., 0, 0] = c + x * x * C
    R[..., 0, 1] = x * y * C - z * s
    R[..., 0, 2] = x * z * C + y * s
    R[..., 1, 0] = y * x * C + z * s
    R[..., 1, 1] = c + y * y * C
    R[..., 1, 2] = y * z * C - x * s
    R[..., 2, 0] = z * x * C - y * s
    R[..., 2, 1] = z * y * C + x * s
    R[..., 2, 2] = c + z * z * C
    return R


def euler_from_entries(order: str, entry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Intrinsic Tait–Bryan angles (degrees) of R = R_i(a)·R_j(b)·R_k(c), b in [-90°, 90°],
    reading the matrix through ``entry(row, column)``
    (so frames-last, component-major arrays need no transpose)."""
    i, j, k = ("XYZ".index(a) for a in order)
    if len({i, j, k}) != 3:
        raise ValueError(f"rotation order {order} repeats an axis; BVH channels name each once")
    s = 1.0 if (j - i) % 3 == 1 else -1.0  # even permutation of XYZ
    mid = np.arcsin(np.clip(s * entry(i, k), -1.0, 1.0))
    first = np.arctan2(-s * entry(j, k), entry(k, k))
    last = np.arctan2(-s * entry(i, j), entry(i, i))
    return np.rad2deg(first), np.rad2deg(mid), np.rad2deg(last)


def log_matrices(R: np.ndarray) -> np.ndarray:
    """(F, 3) rotation vectors of rotations (F, 3, 3); scipy only near a half turn."""
    v = 0.5 * np.stack(
        [R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=-1
    )  # sin θ · axis
    c = 0.5 * (R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2] - 1.0)
    s = np.linalg.norm(v, axis=-1)
    theta = np.arctan2(s, c)
    out = v * np.where(s > 1e-12, theta / np.maximum(s, 1e-300), 1.0)[:, None]
    far = c < -0.9  # within ~25° of a half turn the skew part loses precision
    if far.any():
        out[far] = Rotation.from_matrix(R[far]).as_rotvec()
    return out


def exp_rotvecs(v: np.ndarray) -> np.ndarray:
    """(F, 3, 3) rotations of rotation vectors (F, 3)."""
    angle = np.linalg.norm(v, axis=-1)
    axis = np.where(angle[:, None] > 0, v / np.maximum(angle, 1e-300)[:, None], [1.0, 0, 0])
    return axis_angle_matrices(axis, angle)
