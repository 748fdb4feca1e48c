"""Analytic two-bone IK (hip → knee → ankle), vectorised over frames.

The knee turns about a hinge axis fixed in the knee's own frame (estimated once per clip),
not about the normal of the current leg triangle: that normal is undefined for a straight
leg and flips sign through it, which is what makes naive IK knees pop. The bend always
goes to the knee's natural side, and the reach is clamped with a smooth falloff (the knee
straightens asymptotically instead of snapping when the target leaves the reach).
"""

from __future__ import annotations

import numpy as np


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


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


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(..., 3, 3) shortest-arc rotations taking direction a to direction b."""
    a, b = _unit(a), _unit(b)
    v = np.cross(a, b)
    c = np.sum(a * b, axis=-1)
    K = np.zeros((*v.shape[:-1], 3, 3))
    K[..., 0, 1], K[..., 0, 2] = -v[..., 2], v[..., 1]
    K[..., 1, 0], K[..., 1, 2] = v[..., 2], -v[..., 0]
    K[..., 2, 0], K[..., 2, 1] = -v[..., 1], v[..., 0]
    # Legs never swing by 180° within one solve; guard the division anyway.
    scale = 1.0 / np.maximum(1.0 + c, 1e-12)
    return np.eye(3) + K + (K @ K) * scale[..., None, None]


def soft_limit(x: np.ndarray, low: np.ndarray, high: np.ndarray, width: np.ndarray) -> np.ndarray:
    """x clamped into (low, high) with exponential shoulders of ``width``: C¹, monotone."""
    hi0, lo0 = high - width, low + width
    over = x > hi0
    under = x < lo0
    out = np.array(x, dtype=float, copy=True)
    out[over] = (hi0 + width * (1 - np.exp(-(x - hi0) / width)))[over]
    out[under] = (lo0 - width * (1 - np.exp(-(lo0 - x) / width)))[under]
    return out


def knee_hinge(
    hip: np.ndarray,
    knee: np.ndarray,
    ankle: np.ndarray,
    knee_R: np.ndarray,
    forward: np.ndarray | None = None,
) -> np.ndarray:
    """The knee's hinge axis (3,) in the knee's own frame, oriented so + is flexion.

    The bend-weighted mean of thigh × shin over the clip, expressed in the knee frame; a
    clip with the legs straight throughout falls back on ``forward`` × down.
    """
    cross = np.cross(knee - hip, ankle - knee)
    local = np.einsum("fba,fb->a", knee_R, cross)  # Σ R_kneeᵀ · cross
    if np.linalg.norm(local) > 1e-6 * np.mean(np.linalg.norm(knee - hip, axis=-1)) ** 2:
        return _unit(local)
    down = _unit(np.mean(ankle - hip, axis=0))
    fwd = forward if forward is not None else np.array([0.0, 0.0, 1.0])
    world = _unit(np.cross(fwd, down))
    return _unit(knee_R[0].T @ world)


def two_bone_ik(hip, knee, ankle, target, axis, softness=0.002):
    """Bend the knee about ``axis`` and swing the hip so the ankle reaches ``target``.

    hip, knee, ankle, target: (F, 3) world positions; axis: (F, 3) unit hinge axes in world
    space (+ bends the knee). ``softness``: the clamp's shoulder as a fraction of the leg.

    Returns (swing (F, 3, 3) world rotation about the hip, bend (F,) radians about the axis
    at the knee, reached (F, 3) the ankle's new position).
    """
    u = hip - knee
    v = ankle - knee
    n = _unit(axis)
    v_par = np.sum(v * n, axis=-1, keepdims=True) * n
    A = np.sum(u * (v - v_par), axis=-1)
    B = np.sum(u * np.cross(n, v), axis=-1)
    C = np.sum(u * v_par, axis=-1)
    r = np.maximum(np.hypot(A, B), 1e-12)
    uu, vv = np.sum(u * u, axis=-1), np.sum(v * v, axis=-1)
    d_max = np.sqrt(np.maximum(uu + vv - 2 * (C - r), 0.0))
    d_min = np.sqrt(np.maximum(uu + vv - 2 * (C + r), 0.0))
    to_target = target - hip
    dist = np.linalg.norm(to_target, axis=-1)
    width = softness * (np.sqrt(uu) + np.sqrt(vv))
    d = soft_limit(dist, d_min, d_max, width)
    # u·R(δ)v = C + A cos δ + B sin δ must equal (|u|² + |v|² − d²)/2. Of the two roots,
    # α − acos(·) is the one on the flexion side of straight (straight is at α + π).
    cos_term = np.clip((uu + vv - d * d) / 2 - C, -r, r) / r
    alpha = np.arctan2(B, A)
    bend = np.angle(np.exp(1j * (alpha - np.arccos(cos_term))))
    new_v = (axis_angle_matrices(n, bend) @ v[..., None])[..., 0]
    reached_dir = u * -1 + new_v  # ankle − hip after the bend
    swing = rotation_between(reached_dir, to_target)
    reached = hip + _unit(to_target) * d[..., None]
    return swing, bend, reached
