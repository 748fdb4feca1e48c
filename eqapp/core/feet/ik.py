"""Analytic two-bone IK (hip → knee → ankle), vectorised over frames.

The knee turns about a hinge axis fixed in the knee's own frame (estimated once per clip),
not about the normal of the current leg triangle: that normal is undefined for a straight
leg and flips sign through it, which is what makes naive IK knees pop. The bend always
goes to the knee's natural side, and the reach is clamped with a smooth falloff (the knee
straightens asymptotically instead of snapping when the target leaves the reach).
"""

from __future__ import annotations

import numpy as np

from ..motion.kinematics import cross_fl, dot_fl, unit_fl
from ..motion.rotations import rotation_between_fl

REACH_MARGIN = 0.997  # of the leg's straight length: planted knees keep a little bend


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def soft_limit(x: np.ndarray, low: np.ndarray, high: np.ndarray, width: np.ndarray) -> np.ndarray:
    """x clamped into (low, high) with exponential shoulders of ``width``: C¹, monotone."""
    x = np.asarray(x, dtype=float)
    # the shoulders' edges at the bounds' own shapes (a bound per leg, not per frame); the
    # same values as taken after broadcasting
    hi0, lo0 = np.subtract(high, width), np.add(low, width)
    over, under = x > hi0, x < lo0
    shape = over.shape
    if under.shape != shape:
        shape = np.broadcast_shapes(shape, under.shape)

    def full(a):  # np.broadcast_to costs a few µs even where there is nothing to broadcast
        return a if np.shape(a) == shape else np.broadcast_to(a, shape)

    over, under = full(over), full(under)
    out = np.array(full(x), dtype=float, copy=True)
    if over.any():  # only the few frames in a shoulder
        h, w, xo = (full(a)[over] for a in (hi0, width, x))
        out[over] = h + w * (1 - np.exp(-(xo - h) / w))
    if under.any():
        lo, w, xu = (full(a)[under] for a in (lo0, width, x))
        out[under] = lo - w * (1 - np.exp(-(lo - xu) / w))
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
    hip_fl, knee_fl, ankle_fl, target_fl = (
        np.moveaxis(np.asarray(x, dtype=float), -1, 0) for x in (hip, knee, ankle, target)
    )
    axis = np.moveaxis(np.broadcast_to(axis, np.shape(hip)).astype(float), -1, 0)
    swing, bend, reached = two_bone_ik_fl(hip_fl, knee_fl, ankle_fl, target_fl, axis, softness)
    return np.moveaxis(swing, (0, 1), (-2, -1)), bend, np.moveaxis(reached, 0, -1)


# -- frames last: (3, ...) vectors and (3, 3, ...) matrices ----------------------------------


def two_bone_ik_fl(hip, knee, ankle, target, axis, softness=0.002):
    """:func:`two_bone_ik` with components first: positions and axes (3, ...), the swing
    (3, 3, ...); vectorised over every trailing axis (frames, legs)."""
    return _two_bone_ik_fl(hip, knee, ankle, target, axis, softness)[:3]


def _two_bone_ik_fl(
    hip, knee, ankle, target, axis, softness=0.002, reached=True, limit=None, floor=None
):
    # two_bone_ik_fl, and the bend's cosine and sine (no trigonometric calls: the bend is
    # α − β with cos α, sin α = A/r, B/r and cos β the law-of-cosines term). ``reached``:
    # False to skip the reached positions (None instead). ``limit``: bend → allowed bend
    # (a joint limit); the hip then swings the limited leg toward the target, and where the
    # limited leg would pass below ``floor`` = (up axis index, lowest end height (...) from
    # the hip), toward the floor's height in the target's direction (_above_floor).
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
    # np.clip's values, without its ~5x dispatch cost on array bounds
    cos_term = np.minimum(np.maximum((uu + vv - d * d) / 2 - C, -r), r) / r
    ca = np.where(hyp > 0, A / r, 1.0)  # α = atan2(B, A)
    sa = np.where(hyp > 0, B / r, 0.0)
    sin_term = np.sqrt(np.maximum(1.0 - cos_term * cos_term, 0.0))  # β = acos(cos_term)
    cb = ca * cos_term + sa * sin_term
    sb = sa * cos_term - ca * sin_term
    bend = np.arctan2(sb, cb)  # α − β, in (−π, π]
    if limit is not None:
        bend, cb, sb = _limited(bend, limit(bend), cb, sb)
    new_v = v * cb + n_x_v * sb + n * (nv * (1.0 - cb))  # Rodrigues
    leg = new_v - u  # ankle − hip after the bend
    if limit is not None and floor is not None:
        to_target = _above_floor(to_target, leg, floor[0], floor[1])
    swing = rotation_between_fl(leg, to_target)  # (ankle − hip after the bend) → target
    at = hip + to_target * (d / np.where(dist > 0, dist, 1.0)) if reached else None
    return swing, bend, at, cb, sb


def _limited(bend, limited, cb, sb):
    """The limited bend and its cosine and sine: the algebraic ones (cb, sb, within
    ~1e-16 of cos and sin of ``bend``) kept where the limit left the bend as it was, cos
    and sin taken only where it moved it (a few frames near a limit)."""
    moved = limited != bend
    if moved.any():
        turned = limited[moved]
        cb[moved], sb[moved] = np.cos(turned), np.sin(turned)
    return limited, cb, sb


def _above_floor(to_target: np.ndarray, leg: np.ndarray, up: int, floor: np.ndarray):
    """Where a leg (3, ...) should point so its end stays at or above ``floor`` (...,
    relative to the hip along ``up``): toward the target, unless a leg longer than the
    target's distance would pass below the floor that way; then at the floor's height,
    in the target's horizontal direction (the foot passes fore or aft instead)."""
    length = np.sqrt(dot_fl(leg, leg))
    dist = np.sqrt(dot_fl(to_target, to_target))
    end_height = to_target[up] * length / np.where(dist > 0, dist, 1.0)
    height = np.minimum(floor, to_target[up])  # a target under its floor: its own height
    below = (end_height < height) & (length > dist * (1 + 1e-9))
    if not below.any():
        return to_target
    horiz = np.array(to_target, copy=True)
    horiz[up] = 0.0
    h = np.sqrt(dot_fl(horiz, horiz))
    scale = np.sqrt(np.maximum(length * length - height * height, 0.0)) / np.where(h > 0, h, 1.0)
    aim = horiz * scale
    aim[up] = height
    return np.where(below & (h > 0), aim, to_target)
