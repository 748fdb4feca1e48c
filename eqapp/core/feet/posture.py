"""Posture measures and hinge limits: is a repaired body still a body?

Glossary: F frames, L legs (or any hinge chains: hip → knee → ankle, shoulder → elbow →
wrist). A *hinge* is the axis (3,) a chain's middle joint bends about, fixed in that joint's
own frame and estimated from the ORIGINAL clip (an edit that bends a knee backwards must not
turn the hinge round with it). *Flexion* is the signed angle (radians here, degrees in the
measures) of the lower bone against the upper one about that hinge: 0 straight, + bent the
way the original bends, − bent backwards (past straight).

Measures (all take the chains as Foot records or (top, middle, end) joint triples):

- :func:`knee_flexion` (F, L) degrees about the reference's hinge;
- :func:`knee_past_range` (F, L) degrees past the reference's own flexion range (0 inside);
- :func:`knee_swing` cm: the fore-aft range of each knee's position relative to the pelvis
  along the travel direction, mean over legs (the longer-step edit widens it);
- :func:`stride_swing_ratio`: the same swing per stride (:func:`strides`: heel strike to
  heel strike of one foot, while the body travels), along the body's own heading, the
  edited clip's over the reference's — what a longer step widens, on clips that also
  stand, crouch or turn;
- :func:`pelvis_drop` cm: mean over frames of how much lower the pelvis is than the
  reference's.

:func:`hinge_limits` and :func:`limit_flexion` are the joint limit rectify applies (knees);
they take any chain: :func:`limited_hinges` keeps other hinges (elbows) in their range by
turning the middle joint about its hinge, which rectify applies to the arms.
:func:`reach_offsets` is the least move of the body that lets limited planted legs reach
their feet; :func:`travelling` says when the body is going somewhere (strides, and the
frames on which rectify's root travels the slide an edit adds).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..motion.kinematics import cross_fl, dot_fl
from ..motion.rotations import axis_angle_matrices, rotate_about
from ..motion.units import guess_units
from .ik import knee_hinge, soft_limit

LIMIT_MARGIN_DEG = 2.0  # how far past the original's own range a hinge may bend
TRAVELLING = 0.25  # legs/s (20 cm/s): a body slower than this is standing, not striding
STRIDE_MAX_S = 2.0  # a longer gap between one foot's strikes is a pause, not a stride


def chain_of(leg) -> tuple[int, int, int]:
    """(top, middle, end) joints of a Foot record or of a joint triple."""
    chain = getattr(leg, "chain", leg)
    return int(chain[0]), int(chain[1]), int(chain[2])


def hinge_axis(reference, leg) -> np.ndarray:
    """(3,) the middle joint's hinge in its own frame, from the reference's frames."""
    top, mid, end = chain_of(leg)
    P = reference.global_positions()
    return knee_hinge(P[:, top], P[:, mid], P[:, end], reference.joint_matrices(mid))


def flexion(motion, leg, hinge: np.ndarray) -> np.ndarray:
    """(F,) signed flexion (radians) of ``motion``'s chain about ``hinge`` (middle's frame)."""
    top, mid, end = chain_of(leg)
    P = motion.global_positions()
    return flexion_of(P[:, top], P[:, mid], P[:, end], motion.joint_matrices(mid) @ hinge)


def flexion_of(top, mid, end, axis) -> np.ndarray:
    """(F,) signed angle of (end − mid) against (mid − top) about the world ``axis`` (F, 3)."""
    upper, lower = mid - top, end - mid
    sin = np.einsum("fa,fa->f", np.cross(upper, lower), axis)
    return np.arctan2(sin, np.einsum("fa,fa->f", upper, lower))


def flexion_of_fl(top, mid, end, axis) -> np.ndarray:
    """:func:`flexion_of` frames last: positions and axes (3, ...), flexion (...)."""
    upper, lower = mid - top, end - mid
    return np.arctan2(dot_fl(cross_fl(upper, lower), axis), dot_fl(upper, lower))


@dataclass(frozen=True)
class HingeLimits:
    """A chain's allowed flexion (radians): the reference's own range widened by ``margin``,
    never below straight unless the reference itself went there."""

    hinge: np.ndarray  # (3,) in the middle joint's frame
    low: float
    high: float
    margin: float

    def limit(self, flex: np.ndarray) -> np.ndarray:
        """``flex`` (F,) kept within :meth:`bounds`, smoothly (C¹)."""
        return limit_flexion(flex, self)

    def bounds(self) -> tuple[float, float]:
        """The hard (low, high) flexion: the own range plus the margin; below, straight (0)
        unless the reference itself went past straight (then its own minimum, at least half
        the margin of room)."""
        m = self.margin
        low = min(max(self.low - m, min(self.low, 0.0)), self.low - m / 2)
        return low, self.high + m


def hinge_limits(reference, leg, margin_deg: float = LIMIT_MARGIN_DEG) -> HingeLimits:
    """The limits of a chain from the reference clip's own frames."""
    hinge = hinge_axis(reference, leg)
    flex = flexion(reference, leg, hinge)
    low = float(flex.min()) if len(flex) else 0.0
    high = float(flex.max()) if len(flex) else 0.0
    return HingeLimits(hinge, low, high, np.radians(margin_deg))


def limit_flexion(flex: np.ndarray, limits: HingeLimits) -> np.ndarray:
    """Flexion (…) kept within the limits' :meth:`~HingeLimits.bounds`, with soft (C¹)
    shoulders as wide as the room between the reference's own range and the bound, so
    values inside the reference's own range are returned unchanged."""
    return limit_flexions(np.asarray(flex)[None], [limits])[0]


def limit_flexions(flex: np.ndarray, limits: Sequence[HingeLimits]) -> np.ndarray:
    """Flexion (L, ...) of L chains, each kept within its own limits (:func:`limit_flexion`)."""
    shape = (len(limits),) + (1,) * (np.ndim(flex) - 1)
    bounds = np.array([lim.bounds() for lim in limits])  # (L, 2)
    own = np.array([(lim.low, lim.high) for lim in limits])
    low, high = bounds[:, 0].reshape(shape), bounds[:, 1].reshape(shape)
    w_low = np.maximum(own[:, 0] - bounds[:, 0], 1e-6).reshape(shape)
    w_high = np.maximum(bounds[:, 1] - own[:, 1], 1e-6).reshape(shape)
    out = soft_limit(flex, np.float64(-np.inf), high, w_high)
    return soft_limit(out, low, np.float64(np.inf), w_low)


def limited_hinges(
    motion, reference, chains: Sequence, margin_deg: float = LIMIT_MARGIN_DEG, limits=None
) -> dict[int, np.ndarray]:
    """Middle joint → new local rotation (F, 3, 3) for each chain (Arm/Foot records or
    (top, middle, end) triples) of ``motion`` that bends past the reference's own range
    (:func:`hinge_limits`): the joint turned about its hinge by the least that puts its
    flexion at :func:`limit_flexion`'s value (unchanged inside the range, so chains that
    stay inside are left out, as are, without a look at their flexion, chains that bend
    exactly as the reference's: an unedited clip or a legs-only edit costs next to nothing).
    Everything below it turns with it. ``limits``: the chains' HingeLimits when already
    known (rectify keeps them with the reference's work).

    Only the chains' joints are read (Motion.joint_pieces): a clip built from per-joint
    pieces never assembles its whole (F, J, 3, 3) rotations (nor its channels) here."""
    out = {}
    P = None
    for i, chain in enumerate(chains):
        top, mid, end = chain_of(_chain_joints(chain))
        if _bends_as_reference(motion, reference, top, end):
            continue
        if P is None:
            P = motion.joint_pieces("positions_fl")
        lim = (
            limits[i]
            if limits is not None
            else hinge_limits(reference, (top, mid, end), margin_deg)
        )
        turned = _limited_hinge(motion, P, lim, (top, mid, end))
        if turned is not None:
            out[mid] = turned
    return out


def _limited_hinge(motion, P, lim, chain) -> np.ndarray | None:
    """limited_hinges' new local rotation (F, 3, 3) of one chain's middle joint, or None
    where the chain stays inside its range. Its own function, and the world rotations let go
    once the hinge axis is known: the arrays of one chain are gone before the next chain's
    are made (both chains' were alive at a long clip's rectify peak, 0.2x the channels)."""
    top, mid, end = chain
    R_mid = _frames_first_matrices(motion.joint_pieces("rotations_fl")[mid])
    axis = R_mid @ lim.hinge  # (F, 3) world hinge
    del R_mid
    # contiguous (F, 3), as the frames-first arrays were: einsum sums strided rows in
    # another order
    upper = np.ascontiguousarray((P[mid] - P[top]).T)
    lower = np.ascontiguousarray((P[end] - P[mid]).T)
    flex = flexion_of(-upper, 0 * upper, lower, axis)
    want = lim.limit(flex)
    if np.abs(want - flex).max(initial=0.0) < 1e-9:
        return None
    turn = want - flex
    for _ in range(3):  # exact when the upper bone is off the hinge's plane, too
        now = flexion_of(-upper, 0 * upper, rotate_about(lower, axis, turn), axis)
        turn += want - now
    del upper, lower, axis, flex, want, now
    local = _frames_first_matrices(motion.joint_pieces("local_rotations_fl")[mid])
    return local @ axis_angle_matrices(lim.hinge, turn)


def _bends_as_reference(motion, reference, top: int, end: int) -> bool:
    """True when the joints from below ``top`` down to ``end``'s parent (the middle joint
    and any twist joints) have the reference's local rotations and translations on every
    frame, on the same skeleton: the chain's flexion is then the reference's own, inside
    its range. Read from per-joint pieces, so an edited clip's channels are not built."""
    sk = motion.skeleton
    if sk is not reference.skeleton or motion.n_frames != reference.n_frames:
        return False
    joints, j = [], int(sk.parents[end])
    while j != top and j >= 0:
        joints.append(j)
        j = int(sk.parents[j])
    if j != top:
        return False
    return all(
        np.array_equal(motion.joint_pieces(key)[j], reference.joint_pieces(key)[j])
        for key in ("local_rotations_fl", "local_translations_fl")
        for j in joints
    )


def _frames_first_matrices(piece: np.ndarray) -> np.ndarray:
    # (3, 3, F) → (F, 3, 3), contiguous (a matmul of a strided view rounds differently)
    return np.ascontiguousarray(np.moveaxis(piece, -1, 0))


def _chain_joints(chain):
    """(top, middle, end) of an Arm record (shoulder → elbow → wrist), a Foot or a triple."""
    if hasattr(chain, "elbow"):
        return chain.shoulder, chain.elbow, chain.wrist
    return chain


# -- measures ---------------------------------------------------------------------------------


def knee_flexion(motion, feet: Sequence, reference=None) -> np.ndarray:
    """(F, L) degrees of each leg's knee flexion about the (reference's) hinge."""
    ref = motion if reference is None else reference
    out = [flexion(motion, f, hinge_axis(ref, f)) for f in feet]
    return np.degrees(np.stack(out, axis=1)) if out else np.zeros((motion.n_frames, 0))


def knee_past_range(motion, reference, feet: Sequence) -> np.ndarray:
    """(F, L) degrees each knee bends past the reference's own flexion range (0 inside)."""
    out = []
    for f in feet:
        hinge = hinge_axis(reference, f)
        own = np.degrees(flexion(reference, f, hinge))
        flex = np.degrees(flexion(motion, f, hinge))
        out.append(np.maximum(np.maximum(own.min() - flex, flex - own.max()), 0.0))
    return np.stack(out, axis=1) if out else np.zeros((motion.n_frames, 0))


def _pelvis(motion) -> int:
    """The pelvis joint (the roles'; a static helper root above it never travels)."""
    from ..motion.roles import find_roles

    return find_roles(motion).pelvis or 0


def travel_direction(motion, up: int) -> np.ndarray:
    """(3,) unit horizontal direction of the pelvis's travel (principal axis of its path)."""
    p = motion.global_positions()[:, _pelvis(motion)].copy()
    p[:, up] = 0.0
    d = p[-1] - p[0]
    centred = p - p.mean(axis=0)
    if len(p) > 1 and np.abs(centred).max() > 0:
        axis = np.linalg.svd(centred, full_matrices=False)[2][0]
        axis[up] = 0.0
        d = axis * (1.0 if axis @ d >= 0 else -1.0)
    norm = float(np.linalg.norm(d))
    if norm == 0:
        d = np.eye(3)[(up + 1) % 3]
        norm = 1.0
    return d / norm


def knee_swing(motion, feet: Sequence, direction: np.ndarray | None = None) -> float:
    """cm: fore-aft range of each knee relative to the pelvis along the travel direction,
    mean over legs. ``direction`` (3,): the travel direction (default the clip's own)."""
    units = guess_units(motion)
    if direction is None:
        direction = travel_direction(motion, units.up_index)
    P = motion.global_positions()
    pelvis = _pelvis(motion)
    ranges = []
    for f in feet:
        along = (P[:, chain_of(f)[1]] - P[:, pelvis]) @ direction
        ranges.append(float(along.max() - along.min()))
    return float(np.mean(ranges)) * units.scale_to_cm if ranges else 0.0


def stride_swing_ratio(motion, reference, feet: Sequence, contacts, part: int = 1) -> float:
    """The knees' fore-aft swing per stride, ``motion``'s over ``reference``'s (same
    length): per leg, the knee's range about the pelvis along the reference's heading summed
    over the reference's strides (:func:`strides`), over the reference's sum (a big step
    weighs more than a small one); mean over legs. NaN without a stride. ``part``: the
    chain's joint measured, 1 the knee (the thigh's swing), 2 the ankle (the step itself)."""
    up = guess_units(reference).up_vector
    P0, P1 = reference.global_positions(), motion.global_positions()
    pelvis = _pelvis(reference)
    heading = _heading(P0, feet, up)
    ratios = []
    for f, spans in zip(feet, strides(reference, feet, contacts), strict=True):
        knee = chain_of(f)[part]
        a0 = np.einsum("fa,fa->f", P0[:, knee] - P0[:, pelvis], heading)
        a1 = np.einsum("fa,fa->f", P1[:, knee] - P1[:, pelvis], heading)
        if spans:
            mine = sum(np.ptp(a1[s:e]) for s, e in spans)
            ratios.append(float(mine / max(sum(np.ptp(a0[s:e]) for s, e in spans), 1e-12)))
    return float(np.mean(ratios)) if ratios else float("nan")


def strides(motion, feet: Sequence, contacts) -> list[list[tuple[int, int]]]:
    """Per leg, the (start, end) frames of its strides: one contact's start to the next's,
    shorter than STRIDE_MAX_S, the pelvis travelling faster than TRAVELLING legs/s on 90 %
    of it, carrying the body and the foot itself (the ankle, strike to strike) a quarter of
    a leg at least: less is a shuffle, not a step (the OptiTrack clip's turn moves the
    pelvis 22 cm while the striking foot moves 5)."""
    up, legs = _up_and_legs(motion, feet)
    P = motion.global_positions()
    p = _on_ground(P[:, _pelvis(motion)], up)
    moving = travelling(motion, feet)
    out = []
    for f in feet:
        starts = [s for s, _ in contacts.intervals(f.name)]
        ankle = _on_ground(P[:, chain_of(f)[2]], up)
        out.append(
            [
                (s, e)
                for s, e in itertools.pairwise(starts)
                if e - s < STRIDE_MAX_S * motion.fps
                and moving[s:e].mean() >= 0.9
                and np.linalg.norm(p[e] - p[s]) >= 0.25 * legs
                and np.linalg.norm(ankle[e] - ankle[s]) >= 0.25 * legs
            ]
        )
    return out


def travelling(motion, feet: Sequence) -> np.ndarray:
    """(F,) bool: the pelvis moves horizontally faster than TRAVELLING legs/s (its speed
    smoothed over a quarter of a second): the body is going somewhere, not standing,
    swaying or turning on the spot."""
    from scipy.ndimage import gaussian_filter1d

    up, legs = _up_and_legs(motion, feet)
    p = _on_ground(motion.global_positions()[:, _pelvis(motion)], up)
    speed = np.linalg.norm(np.gradient(p, axis=0), axis=-1) * motion.fps
    return gaussian_filter1d(speed, 0.25 * motion.fps) > TRAVELLING * legs


def _up_and_legs(motion, feet: Sequence) -> tuple[np.ndarray, float]:
    """The clip's (3,) up vector and its leg length (the body's length without legs)."""
    from ..motion.roles import leg_length

    units = guess_units(motion)
    return units.up_vector, leg_length(motion, tuple(feet)) or units.body_length


def _on_ground(v: np.ndarray, up: np.ndarray) -> np.ndarray:
    """(F, 3) vectors with their component along the unit ``up`` (3,) taken out."""
    return v - np.outer(v @ up, up)


def _heading(P: np.ndarray, feet: Sequence, up: np.ndarray) -> np.ndarray:
    """(F, 3) unit horizontal facing of the body, up × (one hip → the other): its sign
    depends on the legs' order, which a range does not see."""
    side = P[:, chain_of(feet[0])[0]] - P[:, chain_of(feet[-1])[0]]
    facing = np.cross(up, _on_ground(side, up))
    return facing / np.maximum(np.linalg.norm(facing, axis=-1, keepdims=True), 1e-12)


def pelvis_drop(reference, motion) -> float:
    """cm: mean over frames of how much lower ``motion``'s pelvis is than ``reference``'s,
    along the reference's up axis (negative when higher)."""
    units = guess_units(reference)
    pelvis = _pelvis(reference)
    up = units.up_vector
    drop = (reference.global_positions()[:, pelvis] - motion.global_positions()[:, pelvis]) @ up
    return float(drop.mean()) * units.scale_to_cm


# -- reach ------------------------------------------------------------------------------------

REACH_STEPS = 8  # Gauss-Newton steps on the legs' shells (curved, so a few)


def reach_offsets(
    hips: np.ndarray,
    targets: np.ndarray,
    shortest: np.ndarray,
    longest: np.ndarray,
    active: np.ndarray,
    movable: np.ndarray,
) -> np.ndarray:
    """(F, 3) the least move of the body (all L hips (L, F, 3) together) that puts each
    active leg's hip → target distance within [shortest, longest] (L, F): a planted knee
    that may fold no further than its limit needs its hip farther from the foot, and the
    other leg must still reach. Per frame where a leg is outside its shell, the least-norm
    step that puts the legs outside (and those already put) on their shell's bound,
    linearised and repeated; only along the ``movable`` (3,) bool axes, and no farther
    than the hips are apart (a body shifted past its own hips leaves the stance: there the
    knee limit has the last word). Zero where every leg is inside."""
    out = np.zeros(hips.shape[1:])
    frames = np.flatnonzero((_shell_miss(hips, targets, shortest, longest, active) > 0).any(0))
    if len(frames) == 0:
        return out
    h, t = hips[:, frames], targets[:, frames]
    lo, hi, on = shortest[:, frames], longest[:, frames], active[:, frames] > 0
    width = np.linalg.norm(h[0] - h[-1], axis=-1) if len(h) > 1 else np.inf
    c = np.zeros((len(frames), 3))
    held = np.zeros(lo.shape, dtype=bool)  # (L, n) legs put on a bound
    bound = np.zeros(lo.shape)  # the bound each held leg is put on
    for _ in range(REACH_STEPS):
        v = t - h - c  # (L, n, 3)
        dist = np.linalg.norm(v, axis=-1)
        for missed, value in ((on & (dist < lo), lo), (on & (dist > hi), hi)):
            bound = np.where(missed, value, bound)
            held |= missed
        want = np.where(held, dist - bound, 0.0)  # how far each held leg must move, along v
        if not (np.abs(want) > 1e-9 * hi).any():
            break
        G = np.where(held[..., None], v / np.maximum(dist, 1e-12)[..., None] * movable, 0.0)
        G = np.moveaxis(G, 0, 1)  # (n, L, 3): a unit move of c along G[i] shortens leg i
        M = G @ np.swapaxes(G, 1, 2) + 1e-12 * np.eye(len(h))
        y = np.linalg.solve(M, np.moveaxis(want, 0, 1)[..., None])[..., 0]
        c += np.einsum("nl,nla->na", y, G)
        norm = np.linalg.norm(c, axis=-1)
        c *= np.minimum(1.0, width / np.maximum(norm, 1e-12))[:, None]
    out[frames] = c
    return out


def _shell_miss(hips, targets, shortest, longest, active) -> np.ndarray:
    """(L, F) how far each active leg's hip → target distance is outside [shortest,
    longest], ≥ 0."""
    dist = np.linalg.norm(targets - hips, axis=-1)
    return active * np.maximum(np.maximum(shortest - dist, dist - longest), 0.0)
