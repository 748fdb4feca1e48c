"""Analytic two-bone IK (hip → knee → ankle), vectorised over frames.

The knee turns about a hinge axis fixed in the knee's own frame (estimated once per clip),
not about the normal of the current leg triangle: that normal is undefined for a straight
leg and flips sign through it, which is what makes naive IK knees pop. The bend always
goes to the knee's natural side, and the reach is clamped with a smooth falloff (the knee
straightens asymptotically instead of snapping when the target leaves the reach).
"""

from __future__ import annotations

import numpy as np

REACH_MARGIN = 0.997  # of the leg's straight length: planted knees keep a little bend


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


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
    x, low, high, width = np.broadcast_arrays(np.asarray(x, dtype=float), low, high, width)
    hi0, lo0 = high - width, low + width
    over = x > hi0
    under = x < lo0
    out = np.array(x, dtype=float, copy=True)
    if over.any():  # only the few frames in a shoulder
        h, w = hi0[over], width[over]
        out[over] = h + w * (1 - np.exp(-(x[over] - h) / w))
    if under.any():
        lo, w = lo0[under], width[under]
        out[under] = lo - w * (1 - np.exp(-(lo - x[under]) / w))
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
    first = [np.moveaxis(np.asarray(x, dtype=float), -1, 0) for x in (hip, knee, ankle, target)]
    axis = np.moveaxis(np.broadcast_to(axis, np.shape(hip)).astype(float), -1, 0)
    swing, bend, reached = two_bone_ik_fl(*first, axis, softness)
    return np.moveaxis(swing, (0, 1), (-2, -1)), bend, np.moveaxis(reached, 0, -1)


# -- components first, frames last: (3, ...) vectors and (3, 3, ...) matrices ----------------


def dot_fl(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross_fl(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        np.subtract(a[j] * b[k], a[k] * b[j], out=out[i])
    return out


def unit_fl(v: np.ndarray) -> np.ndarray:
    n = np.sqrt(dot_fl(v, v))
    return v / np.where(n > 0, n, 1.0)


def matmul_fl(A: np.ndarray, B: np.ndarray, transpose_a: bool = False) -> np.ndarray:
    """A·B (or Aᵀ·B) of (3, 3, ...) matrix stacks."""
    return np.einsum("ba...,bc...->ac..." if transpose_a else "ab...,bc...->ac...", A, B)


def matvec_fl(A: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("ab...,b...->a...", A, v)


def axis_angle_fl(axis: np.ndarray, angle: np.ndarray, cos_sin=None) -> np.ndarray:
    """(3, 3, ...) rotations by ``angle`` (...) about unit ``axis`` (3, ...) or (3,);
    ``cos_sin``: the angle's (cos, sin) when already known (``angle`` then unused)."""
    c, s = (np.cos(angle), np.sin(angle)) if cos_sin is None else cos_sin
    axis = np.asarray(axis)
    if axis.ndim == 1:
        axis = axis.reshape(3, *([1] * np.ndim(c)))
    shape = np.broadcast_shapes(axis.shape[1:], np.shape(c))
    C = 1.0 - c
    R = np.empty((3, 3, *shape))
    for i in range(3):
        R[i, i] = c + axis[i] * axis[i] * C
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        sym = axis[i] * axis[j] * C
        skew = axis[k] * s
        np.subtract(sym, skew, out=R[i, j])
        np.add(sym, skew, out=R[j, i])
    return R


def rotation_between_fl(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3, 3, ...) shortest-arc rotations taking directions a (3, ...) to b (3, ...):
    c·I + [v]× + v vᵀ / (1 + c), v = â × b̂, c = â · b̂."""
    a, b = unit_fl(a), unit_fl(b)
    v = cross_fl(a, b)
    c = dot_fl(a, b)
    # Legs never swing by 180° within one solve; guard the division anyway.
    w = v * (1.0 / np.maximum(1.0 + c, 1e-12))
    R = np.empty((3, 3, *c.shape))
    for i in range(3):
        R[i, i] = c + v[i] * w[i]
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        sym = v[i] * w[j]
        np.subtract(sym, v[k], out=R[i, j])
        np.add(sym, v[k], out=R[j, i])
    return R


def two_bone_ik_fl(hip, knee, ankle, target, axis, softness=0.002):
    """:func:`two_bone_ik` with components first: positions and axes (3, ...), the swing
    (3, 3, ...); vectorised over every trailing axis (frames, legs)."""
    return _two_bone_ik_fl(hip, knee, ankle, target, axis, softness)[:3]


def _two_bone_ik_fl(hip, knee, ankle, target, axis, softness=0.002, reached=True):
    # two_bone_ik_fl, and the bend's cosine and sine (no trigonometric calls: the bend is
    # α − β with cos α, sin α = A/r, B/r and cos β the law-of-cosines term). ``reached``:
    # False to skip the reached positions (None instead).
    u = hip - knee
    v = ankle - knee
    n = unit_fl(axis)
    nv = dot_fl(v, n)
    n_x_v = cross_fl(n, v)
    C = nv * dot_fl(u, n)
    A = dot_fl(u, v) - C
    B = dot_fl(u, n_x_v)
    hyp = np.sqrt(A * A + B * B)
    r = np.maximum(hyp, 1e-12)
    uu, vv = dot_fl(u, u), dot_fl(v, v)
    d_max = np.sqrt(np.maximum(uu + vv - 2 * (C - r), 0.0))
    d_min = np.sqrt(np.maximum(uu + vv - 2 * (C + r), 0.0))
    to_target = target - hip
    dist = np.sqrt(dot_fl(to_target, to_target))
    width = softness * (np.sqrt(uu) + np.sqrt(vv))
    d = soft_limit(dist, d_min, d_max, width)
    # u·R(δ)v = C + A cos δ + B sin δ must equal (|u|² + |v|² − d²)/2. Of the two roots,
    # α − acos(·) is the one on the flexion side of straight (straight is at α + π).
    cos_term = np.clip((uu + vv - d * d) / 2 - C, -r, r) / r
    ca = np.where(hyp > 0, A / r, 1.0)  # α = atan2(B, A)
    sa = np.where(hyp > 0, B / r, 0.0)
    sin_term = np.sqrt(np.maximum(1.0 - cos_term * cos_term, 0.0))  # β = acos(cos_term)
    cb = ca * cos_term + sa * sin_term
    sb = sa * cos_term - ca * sin_term
    bend = np.arctan2(sb, cb)  # α − β, in (−π, π]
    new_v = v * cb + n_x_v * sb + n * (nv * (1.0 - cb))  # Rodrigues
    swing = rotation_between_fl(new_v - u, to_target)  # (ankle − hip after the bend) → target
    at = hip + to_target * (d / np.where(dist > 0, dist, 1.0)) if reached else None
    return swing, bend, at, cb, sb
