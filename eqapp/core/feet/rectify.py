"""Spacetime rectification (paper §4): repair the feet of an edited clip.

Contacts come from the original clip. Fast mode, in order:

1. Foot orientation: on contact frames the original's (the foot rolls as it did), elsewhere
   the edited one, the correction eased in and out by a banded least-squares solve.
2. Root travel: the horizontal root offset δ(t) that makes the planted points still — the
   velocity of each planted point plus δ̇ is driven to zero, δ kept smooth (banded solve).
   Longer steps therefore travel farther instead of sliding; only while the original
   travels (standing or turning on the spot, a foot the edit moved is a pose the leg takes),
   and the offset comes to rest after the last contact.
3. Anchors: one per stance, the mean planted position after the root offset, on the
   ground plane; a toe-only contact pivots about the toe point of the same stance.
4. Ankle targets: the anchors on contact frames, the edited ankle plus a smoothly eased
   offset elsewhere (banded solve with the contact frames pinned, and the frame just off a
   stance pinned as far as the stance's true edge reaches toward it: Contacts.stance_edges,
   between frames below the detection's 120 Hz), then lifted above the ground on every
   frame.
5. Root height: lowered, smoothly, where a planted leg would have to over-stretch more
   than the reference's own leg does at its anchors (on frames where the legs are the
   reference's; an unedited clip keeps its hips), the reach taken at each stance's true
   edges too, so the drop does not depend on the frame rate. With ``limits`` on, the
   body also shifts toward the farther foot where a planted knee would otherwise fold past
   its own range (posture.reach_offsets).
6. Analytic two-bone IK on every frame (eqapp.core.feet.ik), the knee bending about its
   hinge taken from the ORIGINAL's own frames (the edit may bend a knee backwards; its hinge
   must not turn round with it) and, with ``limits`` on, kept within the original's own
   flexion range (eqapp.core.feet.posture.hinge_limits), the hip swinging the limited leg
   toward the target; the ankle set to the target foot orientation; channels written back
   through motion_from_local (continuous Euler).
7. With ``limits`` on, the elbows likewise kept within the original's own flexion range
   (posture.limited_hinges: the elbow turned about its hinge, the hand with it).

Everything that depends only on the reference clip and its contacts (masks, stances,
pivots, the factored smoothing systems) is kept between calls in a small cache keyed on the
identity of the reference Motion and the Contacts object (both immutable; held weakly):
the window rectifies every slider change against the same pair. The legs are solved
together, components first and frames last (vectorised, no per-frame Python).

``mode="optimize"`` refines the leg rotations of the fast result, on its root path, with a
spacetime least-squares solve per leg (eqapp.core.feet.optimize): closest to the edited
motion and smooth, the anchors, floors and knee limits as heavy residuals.
"""

from __future__ import annotations

import functools
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from ..motion.kinematics import (
    descendants,
    dot_fl,
    forward_pieces,
    matmul_fl,
    matvec_fl,
)
from ..motion.motion import (
    Motion,
    OverlayPieces,
    WorldChain,
    motion_from_local,
    raw_piece,
)
from ..motion.roles import Foot, find_feet, find_roles
from ..motion.rotations import axis_angle_fl, euler_nearest_fl, exp_fl, log_fl, rotate_about
from ..motion.units import guess_units
from ..threads import single_threaded
from .banded import Banded, Held, seconds_to_weight
from .contacts import GRID_HZ, Contacts, detect_contacts
from .ik import REACH_MARGIN, _two_bone_ik_fl
from .optimize import Joints, optimize
from .posture import (
    HingeLimits,
    flexion_of_fl,
    hinge_limits,
    limit_flexions,
    limited_hinges,
    reach_offsets,
    travelling,
)

# Smoothing time constants (seconds): how quickly corrections ease in and out.
ROOT_SMOOTH_S = 0.08
EASE_S = 0.12
DROP_SMOOTH_S = 0.3
ENVELOPE_PASSES = 4  # re-pinning passes: 12 move the hips < 0.2 mm more, at 3x the cost
SAME_LEGS = 0.01  # of the leg's length: legs this far from the reference's count as edited
ROLL_MAX_DEG = 40.0  # how far a planted foot may roll onto its toe to reach
ROLL_STEPS = 41  # roll angles tried (1 degree apart)
_ROLL_ANGLES = np.radians(np.linspace(0.0, ROLL_MAX_DEG, ROLL_STEPS))  # (A,) the grid
_ROLL_ANGLES.setflags(write=False)
LANDING_REACH = 0.25  # legs: how far along its swing a landing foot may come down
LANDING_STEPS = 33  # knee openings tried between the edit's flexion and the reference's
_LANDING_GRID = np.linspace(0.0, 1.0, LANDING_STEPS)[:, None]  # (G, 1) the openings tried
_LANDING_GRID.setflags(write=False)
ROLL_PAD_S = 4 * EASE_S  # the foot roll's solve: window first tried around rolling frames
ROLL_EDGE = 1e-18  # of the roll's peak: a window whose edges are below this stands for the clip
ROLL_HEEL_W = 1e6  # a planted heel stays down (vs 1 in the air); 10-1000 let it rise a few
# frames early: 3-7 % less jitter, but the contacts count it as slide (0.085 cm on 131_01)


#: Above this many bytes of a clip's world rotations (9 · 8 · J · F) its result keeps what
#: rebuilds the turned joints' new world rotations (the legs', the arms' under limited
#: elbows) instead of them (1.3x the channels per result); below it the arrays, faster to
#: read again (the window draws every result).
COMPACT_RESULT_BYTES = 128 * 2**20


class RectifyError(ValueError):
    """Rectification cannot run on this input (no feet, mismatched clips, bad contacts)."""


@dataclass(frozen=True)
class RectifyResult:
    motion: Motion
    anchors: np.ndarray  # (N, 3) file units, on the ground
    anchor_feet: list[str]
    anchor_frames: list[tuple[int, int]]


def rectify(
    edited: Motion,
    reference: Motion | None = None,
    contacts: Contacts | None = None,
    mode: str = "fast",
    feet=None,
    limits: bool = True,
) -> Motion:
    """The edited clip with its feet planted where the reference's (original's) were.

    ``limits``: keep each knee and elbow within the reference's own flexion range (plus
    posture.LIMIT_MARGIN_DEG, never past straight unless the reference was), in both modes.
    """
    return solve_rectify(edited, reference, contacts, mode, feet, limits).motion


def solve_rectify(
    edited: Motion,
    reference: Motion | None = None,
    contacts: Contacts | None = None,
    mode: str = "fast",
    feet=None,
    limits: bool = True,
) -> RectifyResult:
    """rectify() with the anchors it planted, for the window to draw."""
    if mode not in ("fast", "optimize"):
        raise RectifyError(f"unknown rectify mode {mode!r}; expected 'fast' or 'optimize'")
    if feet is None or isinstance(feet, dict):
        feet = find_feet(reference if reference is not None else edited, feet)
    source = reference if reference is not None else edited
    if source.n_frames != edited.n_frames:
        raise RectifyError(
            f"the reference has {source.n_frames} frames, the edited clip "
            f"{edited.n_frames}; time-warp one onto the other first"
        )
    if contacts is None:
        contacts = detect_contacts(source, feet, guess_units(source))
    if contacts.n_frames != edited.n_frames:
        raise RectifyError(
            f"contacts cover {contacts.n_frames} frames, the clip has {edited.n_frames}"
        )
    if edited.skeleton.position_columns[0] == {}:
        raise RectifyError("the root has no position channels, so the root cannot travel")
    # small banded solves and 3x3 products: BLAS threads only fight each other and the cores
    with single_threaded():
        return _Solver(edited, source, contacts, feet, limits).solve(mode)


# -- the repaired clip -----------------------------------------------------------------------


def _compact(edited: Motion) -> bool:
    """Whether a result of ``edited`` keeps what rebuilds its turned joints' world rotations
    rather than the arrays (:data:`COMPACT_RESULT_BYTES`)."""
    return 72 * edited.skeleton.n_joints * edited.n_frames > COMPACT_RESULT_BYTES


def _motion_with(
    edited: Motion,
    shift: np.ndarray,
    local: dict[int, np.ndarray],
    known: dict[int, np.ndarray] | None = None,
    later=None,
    rebuilt: dict | None = None,
) -> Motion:
    """``edited`` with the root moved by ``shift`` (F, 3) and the joints of ``local``
    (joint → (3, 3, F) local rotation, frames last) turned; everything else unchanged.

    The output is built from per-joint pieces (Motion.from_arrays): the joints' global
    rotations are shared with ``edited`` (forward kinematics redone only below the turned
    joints: the others just move with the root), so a slider move never copies the body.
    Its channels are computed on first use (only the turned joints' Euler channels anew,
    nearest the edited channels); its local rotations from those if asked for.
    ``known``: new global rotations (joint → (3, 3, F)) the caller already has; ``later``:
    None, or a function giving the local rotations of more turned joints, all in ``known``
    (only the channels need them). ``rebuilt``: None (the result keeps the new global
    rotations), or (a long clip) joint → what gives a ``known`` joint's when called: the
    result keeps those, the other ``known`` arrays, and for every other joint below the
    turned ones a :class:`~..motion.motion.WorldChain` from them (the same values).
    """
    sk = edited.skeleton
    turned = [*local, *(known or {})]
    if later is not None and any(len(sk.rotation_orders[j]) != 3 for j in turned):
        local, later = {**local, **later()}, None
    if any(len(sk.rotation_orders[j]) != 3 for j in local):
        return _motion_with_slow(edited, shift, local)
    move = np.ascontiguousarray(shift.T)  # (3, F)
    t = list(edited.joint_pieces("local_translations_fl"))
    t[0] = t[0] + move
    Rg = OverlayPieces(edited.joint_pieces("rotations_fl"), {})  # the edit's: not all read
    below = descendants(sk.parents, list(dict.fromkeys(turned)))
    edit_pg = edited.joint_pieces("positions_fl")
    redone = set(below.tolist())
    R = edited.joint_pieces("local_rotations_fl")
    release = None
    if rebuilt is None:  # the others move along with the root
        pg: list = [p if j in redone else p + move for j, p in enumerate(edit_pg)]
    else:  # only the turned joints' ancestors' moved positions made, for the kinematics
        pg = _above_moved(sk.parents, below, edit_pg, move)
        held = {**(known or {}), **rebuilt}  # what the result keeps of the new rotations
        release = _world_release(sk.parents, R, Rg, below, local, held)
    forward_pieces(sk.parents, R, t, Rg, pg, below, replaced=local, known=known, release=release)
    positions: Sequence[np.ndarray] = pg
    if rebuilt is not None:  # a long result: every joint's positions made when read
        fk = _BelowPositions(sk.parents, (R, t, Rg.base, edit_pg, move), below, local, held)
        fk.seen(pg)
        own = {
            j: fk.joint(j) if j in redone else _Shifted(edit_pg, j, move) for j in range(len(pg))
        }
        positions = OverlayPieces(edit_pg, own)
    root_t, known_joints = t[0], set(known or {})  # the closures hold no known arrays

    def channels() -> np.ndarray:
        return _channels_with(edited, root_t, _all_local(local, later))

    return Motion.from_arrays(
        sk,
        edited.frame_time,
        None,
        n_frames=edited.n_frames,
        source=edited.source,
        deferred={"channels": channels},
        # fresh each call: the BVH writer reads them once without the result keeping them
        channels_copy=channels,
        channel_columns=lambda columns: _columns_with(
            edited, root_t, local, (later, known_joints), columns
        ),
        pieces={"local_translations_fl": t, "rotations_fl": Rg, "positions_fl": positions},
    )


class _BelowPositions:
    """The positions (3, F) of the joints below the turned ones, from what a long result
    keeps (the IK's arrays, what rebuilds the rest, the edit's pieces): forward kinematics
    again over those joints, as when the result was made (the same values), all at once on
    a read. Held weakly once made: while a reader holds them (the window's points of a
    result), reads give the same arrays; nobody holding them, they are let go. The joints
    made on a read but not asked for are kept until they are (a reader of every joint's
    makes them once), then only weakly."""

    def __init__(self, parents, sources: tuple, below, local: dict, held: dict):
        self.parents, self.sources, self.below = parents, sources, [int(j) for j in below]
        self.local, self.held = local, held
        self._made: dict[int, weakref.ref] = {}
        self._pending: dict[int, np.ndarray] = {}

    def seen(self, pg) -> None:
        """``pg``: positions just made for these joints (kept weakly)."""
        for j in self.below:
            pg[j].setflags(write=False)
            self._made[j] = weakref.ref(pg[j])

    def joint(self, j: int):
        """What gives joint ``j``'s (3, F) positions when called."""
        return lambda: self.position(j)

    def position(self, j: int) -> np.ndarray:
        made = self._made[j]()
        if made is not None:
            self._pending.pop(j, None)
            return made
        pending = self._pending.pop(j, None)
        if pending is not None:
            return pending
        self._pending = self.positions()
        return self._pending.pop(j)

    def positions(self) -> dict[int, np.ndarray]:
        """Joint → (3, F) every one's positions, made anew (and kept weakly)."""
        R, t, world, edit_pg, move = self.sources
        Rg = OverlayPieces(world, {})
        pg = _above_moved(self.parents, self.below, edit_pg, move)
        known = {j: v if isinstance(v, np.ndarray) else v() for j, v in self.held.items()}
        forward_pieces(self.parents, R, t, Rg, pg, self.below, replaced=self.local, known=known)
        self.seen(pg)
        return {j: pg[j] for j in self.below}


def _above_moved(parents, below, edit_pg, move) -> list:
    """Positions (3, F) per joint for forward_pieces over the joints ``below``: the parents
    of those joints that are not themselves below, as the edit has them moved by ``move``;
    None for every other joint (forward_pieces makes the ones below)."""
    pg: list = [None] * len(parents)
    inside = {int(j) for j in below}
    for j in {int(parents[j]) for j in inside} - inside - {-1}:
        pg[j] = edit_pg[j] + move
    return pg


class _Shifted:
    """Called, joint ``j``'s positions (3, F) of ``pieces`` moved by ``move`` (3, F): an
    unturned joint of a long result moves with the root, computed when read, not kept
    (0.03x the channels a joint)."""

    def __init__(self, pieces: Sequence[np.ndarray], j: int, move: np.ndarray):
        self.pieces, self.j, self.move = pieces, j, move

    def __call__(self) -> np.ndarray:
        out = self.pieces[self.j] + self.move
        out.setflags(write=False)
        return out


def _world_release(parents, R, Rg: OverlayPieces, below, local: dict, held: dict):
    """For forward_pieces' ``release``: a joint of ``held`` → what it holds (a known array,
    or what rebuilds it); any other joint below the turned ones → a WorldChain from its
    nearest ancestor that is held or unmoved (the edit's, as the edit has it), through the
    turned joints' new local rotations (``local``) and the edit's for the others."""
    moved = {int(j) for j in below}

    def release(j: int):
        if j in held:
            return held[j]
        chain, k = [], j
        while k >= 0 and k in moved and k not in held:
            chain.append(k)
            k = int(parents[k])
        start = None if k < 0 else held[k] if k in held else raw_piece(Rg, k)
        parts = tuple(local[i] if i in local else raw_piece(R, i) for i in reversed(chain))
        return WorldChain(start, parts)

    return release


def _all_local(local: dict, later) -> dict:
    return local if later is None else {**local, **later()}


def _channels_with(edited: Motion, root_t: np.ndarray, local: dict[int, np.ndarray]):
    """(F, C) ``edited``'s channels with the root's position channels from ``root_t`` (3, F)
    and the Euler channels of the joints of ``local`` (three-axis orders) from those local
    rotations (3, 3, F), nearest the edited channels."""
    sk = edited.skeleton
    channels = edited.channels_copy()  # the edit's own are not built for it
    for axis, column in sk.position_columns[0].items():
        channels[:, column] = root_t[axis]
    by_columns = channels.T  # (C, F) view: the edit's, but for the root position columns
    # a joint at a time (per joint and frame, the same values as a stack of them): a long
    # clip's stack of the turned joints' rotations was 0.8x the channels
    for j in local:
        cols = sk.rotation_columns[j][None]  # (1, 3)
        angles = euler_nearest_fl(sk.rotation_orders[j], local[j][:, :, None], by_columns[cols.T])
        channels[:, cols.T] = angles.transpose(2, 0, 1)
    return channels


def _columns_with(edited: Motion, root_t: np.ndarray, local: dict, more, columns) -> np.ndarray:
    """(F, k) ``_channels_with(...)[:, columns]``, made for those columns alone: the window's
    plots read one joint's channels of each repaired result, and building them all took
    6-8 ms of the UI thread per plot update. ``more``: (later, the joints it gives), ``later``
    as in :func:`_motion_with`, called only when one of its joints is asked for."""
    later, later_joints = more
    sk = edited.skeleton
    out = np.array(edited.channel_columns(columns), dtype=np.float64)
    at = {int(c): k for k, c in enumerate(columns)}
    for axis, column in sk.position_columns[0].items():
        if int(column) in at:
            out[:, at[int(column)]] = root_t[axis]
    wanted = {j for j in range(sk.n_joints) if any(int(c) in at for c in sk.rotation_columns[j])}
    turned = _all_local(local, later) if wanted & (later_joints - set(local)) else local
    for j in sorted(wanted & set(turned)):
        rc = np.asarray(sk.rotation_columns[j], dtype=np.intp)
        reference = edited.channel_columns(rc).T[:, None]  # (3, 1, F), the edit's own
        angles = euler_nearest_fl(sk.rotation_orders[j], turned[j][:, :, None], reference)
        for a, c in enumerate(rc):
            if int(c) in at:
                out[:, at[int(c)]] = angles[a, 0]
    return out


def _motion_with_slow(edited: Motion, shift: np.ndarray, local: dict[int, np.ndarray]) -> Motion:
    # A joint with one or two rotation channels: the general path through quaternions.
    L = np.array(edited.local_matrices())
    T = np.array(edited.local_translations())
    T[:, 0] += shift
    for j, M in local.items():
        L[:, j] = np.moveaxis(M, -1, 0)
    return motion_from_local(edited, L, T)


def _roll_system(w: np.ndarray, fps: float) -> Banded:
    """The foot roll's smoothing system (_Solver._smooth_above) for data weights ``w`` (F,)."""
    first, second = _roll_weights(fps)
    return Banded(w, second, first, 1e-9)


@functools.lru_cache(maxsize=8)
def _roll_weights(fps: float) -> tuple[float, float]:
    """_roll_system's first- and second-difference weights at ``fps`` (made per window
    pass otherwise)."""
    first = seconds_to_weight(EASE_S, fps, 1)
    return first, first * first / 16


def _roll_windows(frames: np.ndarray, pad: int, n: int) -> list[tuple[int, int]]:
    """(start, stop) ranges covering ``frames`` (sorted indices) ± ``pad`` within 0:n,
    overlapping ones merged."""
    out: list[tuple[int, int]] = []
    for f in frames.tolist():
        start, stop = max(f - pad, 0), min(f + pad + 1, n)
        if out and start <= out[-1][1]:
            out[-1] = (out[-1][0], stop)
        else:
            out.append((start, stop))
    return out


def _cross_up(v: np.ndarray, up: int) -> np.ndarray:
    """(F, 3) v × e_up for vectors v (F, 3): np.cross's values, without its generality."""
    out = np.zeros_like(v)
    a, b = (up + 1) % 3, (up + 2) % 3
    out[:, a] = v[:, b]
    np.negative(v[:, a], out=out[:, b])
    return out


def _unit_rows(v: np.ndarray) -> np.ndarray:
    """(F, 3) rows of v scaled to unit length (a zero row stays zero)."""
    n = np.maximum(_row_norms(v), 1e-12)
    out = np.empty(v.shape)
    for a in range(3):  # a column at a time: broadcast, numpy divided three per loop
        np.divide(v[:, a], n, out=out[:, a])
    return out


def _cos_sin(angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cos, sin) of angles (F,) ≥ 0 that are zero on most frames (a foot's roll): made
    only where they are not (libm's values element by element; exactly 1 and +0 at +0)."""
    turning = np.flatnonzero((angle != 0) | np.signbit(angle))  # a -0 keeps its own sine
    if 2 * len(turning) > len(angle):
        return np.cos(angle), np.sin(angle)
    c, s = np.ones(len(angle)), np.zeros(len(angle))
    a = angle[turning]
    c[turning], s[turning] = np.cos(a), np.sin(a)
    return c, s


def _rows(x: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """``x[frames]`` for an index array ``frames`` (the same values): np.take's copy, where
    numpy's fancy indexing of (F, 3) rows copies each row through a buffered iterator
    (13x slower on 1,500 rows)."""
    if x.ndim == 2 and not x.flags.c_contiguous and x.flags.f_contiguous:
        # frames last ((3, F) transposed): taken along the frames of that layout (np.take
        # along axis 0 made a transposing C copy of the whole array first: 12x slower)
        return np.take(x.T, frames, axis=1).T
    return np.take(x, frames, axis=0)


def _set_rows(x: np.ndarray, frames: np.ndarray, values: np.ndarray) -> None:
    """(in place) ``x[frames] = values`` for an index array ``frames``: a component at a
    time where ``x`` (F, 3) is frames last (numpy's 2-D fancy assignment there copied
    each three-element row through a buffered iterator: 4x slower)."""
    if x.ndim == 2 and not x.flags.c_contiguous and x.flags.f_contiguous:
        by_axis = x.T
        for a in range(x.shape[1]):
            by_axis[a][frames] = values[:, a]
    else:
        x[frames] = values


def _any_rows(x: np.ndarray) -> np.ndarray:
    """(F,) ``np.any(x, axis=-1)`` of booleans (F, 3), without a reduction per row."""
    return x[:, 0] | x[:, 1] | x[:, 2]


def _stacked(pieces: Sequence[np.ndarray], joints) -> np.ndarray:
    """(3, k, F) or (3, 3, k, F): the per-joint pieces of ``joints`` side by side."""
    return np.stack([pieces[j] for j in joints], axis=-2)


def _row_norms(v: np.ndarray) -> np.ndarray:
    """(...,) lengths of vectors v (..., 3): np.linalg.norm(v, axis=-1)'s values (the same
    squares summed in the same order), without a reduction per vector."""
    s = v * v
    return np.sqrt(s[..., 0] + s[..., 1] + s[..., 2])


def _stacked_moved(pieces: Sequence[np.ndarray], joints, shift: np.ndarray) -> np.ndarray:
    """(3, k, F) the positions (3, F) of ``joints`` side by side, each moved by ``shift``
    (F, 3): ``_stacked(pieces, joints) + shift.T[:, None]``, written in place."""
    out = np.empty((3, len(joints), shift.shape[0]))
    move = shift.T
    for i, j in enumerate(joints):
        np.add(pieces[j], move, out=out[:, i])
    return out


def _crossing(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(F,) where each column of y (len(x), F), falling along x, first reaches 0: linear
    between the grid points x; x[-1] where it never does."""
    ok = y <= 0
    i = np.where(ok.any(axis=0), ok.argmax(axis=0), len(x) - 1)
    j = np.maximum(i - 1, 0)
    cols = np.arange(y.shape[1])
    y0, y1 = y[j, cols], y[i, cols]
    t = np.where((i > 0) & (y0 > y1), y0 / np.where(y0 > y1, y0 - y1, 1.0), 1.0)
    return x[j] + np.clip(t, 0.0, 1.0) * (x[i] - x[j])


def _brackets(values: np.ndarray, pinned: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F,) each frame's range between zero and the ``values`` at the nearest ``pinned``
    frame on either side (a clip end counts as zero): low, high."""
    n = len(values)
    idx = np.arange(n)
    left = np.maximum.accumulate(np.where(pinned, idx, -1))
    right = np.minimum.accumulate(np.where(pinned, idx, n)[::-1])[::-1]
    a = np.where(left >= 0, values[np.maximum(left, 0)], 0.0)
    b = np.where(right < n, values[np.minimum(right, n - 1)], 0.0)
    return np.minimum(np.minimum(a, b), 0.0), np.maximum(np.maximum(a, b), 0.0)


def _at_times(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(n, ...) samples x (F, ...) at fractional frames t (n,), 0 <= t <= F - 1: cubic
    through the four frames around each (a hip passing its lowest point between two 24 fps
    frames is 3 mm under their straight line), linear on a clip of fewer than four."""
    n = len(x)
    i = np.clip(np.floor(t).astype(int), 0, n - 2)
    shape = (-1, *([1] * (x.ndim - 1)))
    if n < 4:
        u = (t - i).reshape(shape)
        return x[i] * (1.0 - u) + x[i + 1] * u
    # Lagrange weights of frames i - 1 .. i + 2 (shifted inside the clip at its ends)
    j = np.clip(i - 1, 0, n - 4)
    v = (t - j - 1).reshape(shape)
    w = [
        -v * (v - 1) * (v - 2) / 6,
        (v + 1) * (v - 1) * (v - 2) / 2,
        -(v + 1) * v * (v - 2) / 2,
        (v + 1) * v * (v - 1) / 6,
    ]
    return x[j] * w[0] + x[j + 1] * w[1] + x[j + 2] * w[2] + x[j + 3] * w[3]


def _passing(n: int) -> np.ndarray:
    """(n,) 0 → 1 over n frames (1 on the frame after), with continuous speed and
    acceleration at both ends: the integral of a sin² window (a constant-speed ramp's
    corners show as a jolt of the hips)."""
    u = np.arange(n) / max(n, 1)
    return u - np.sin(2 * np.pi * u) / (2 * np.pi)


def _nearest_true(mask: np.ndarray) -> np.ndarray:
    """(F,) for each frame the index of the nearest True frame of ``mask`` (itself where
    True; every frame where there is none)."""
    frames = np.arange(len(mask))
    hits = np.flatnonzero(mask)
    if len(hits) == 0:
        return frames
    after = np.clip(np.searchsorted(hits, frames), 0, len(hits) - 1)
    before = np.clip(after - 1, 0, len(hits) - 1)
    pick = np.where(np.abs(hits[before] - frames) <= np.abs(hits[after] - frames), before, after)
    return hits[pick]


# -- what depends only on the reference clip and its contacts -------------------------------


@dataclass(frozen=True)
class _Pivots:
    """Toe-only frames of a foot's stances: ``to`` frames keep the toe where it was at the
    nearest heel-planted ``frm`` frame; ``groups`` (stances with no heel) pivot about the
    toe's mean."""

    to: np.ndarray
    frm: np.ndarray
    groups: tuple[np.ndarray, ...]


@dataclass(frozen=True)
class _StanceFrames:
    """A foot's planted frames in order, each one's stance, where each stance starts in that
    order, and the stances' sizes."""

    frames: np.ndarray
    stance: np.ndarray
    starts: np.ndarray
    sizes: np.ndarray


@dataclass(frozen=True)
class _FootPlan:
    """What one foot's repair needs of the reference clip and its contacts."""

    planted: np.ndarray  # (F,) bool
    stances: list[tuple[int, int]]
    # (S, 2) where each stance truly starts and ends, fractional frames (Contacts.stance_edges)
    edges: np.ndarray
    pivots: _Pivots
    stance_frames: _StanceFrames
    ease: Banded | None  # eases corrections out of the planted frames
    ankle_R: np.ndarray  # (3, 3, F) the reference's ankle orientation
    stretch: np.ndarray  # (F,) how far the reference stretched the leg (hip → ankle)
    leg_vector: np.ndarray  # (3, F) hip → ankle in the reference
    both: np.ndarray | None  # (F − 1,) frame pairs within one stance
    knee: HingeLimits  # the knee's hinge and flexion range, from the reference's own frames
    landing_flexion: np.ndarray  # (stances,) the reference's knee flexion at each stance's start
    heel: np.ndarray  # (F,) bool, the heel planted
    toe_only: np.ndarray  # (F,) bool, planted on the toe alone (the heel up)
    nearest_planted: np.ndarray  # (F,) each frame's nearest planted frame (_nearest_true)
    roll_ease: Banded  # the foot roll's first smoothing pass (_Solver._smooth_above)
    pivot: np.ndarray  # (F,) where a rolling foot turns: 1 about its toe, 0 about its ankle
    firsts: np.ndarray  # (S,) int, each stance's first frame
    lasts: np.ndarray  # (S,) int, each stance's last frame
    #: the foot roll's window systems already made (_Solver._smooth_window)
    roll_systems: _RollSystems = field(default_factory=lambda: _RollSystems())


class _RollSystems:
    """One foot's roll smoothing systems (_Solver._smooth_window) by window and re-pinning:
    a window's first pass solves the plan's weights on its frames, each later pass those
    plus a pin on the frames the pass before dipped under, so the window and those frames
    (a few bytes) name its weights; Banded's own store names them by their bytes, copied
    and hashed on every pass (several hundred weights; cmu_01_01: ~32 passes a call, 0.2 M
    instructions of hashing). At most BUDGET floats of systems held (the bands and factor
    are Banded's store's own arrays); a slider step re-pins mostly the frames the last one
    did."""

    BUDGET = 250_000

    def __init__(self):
        self._held = Held(self.BUDGET)

    def get(self, key: tuple, w: np.ndarray, fps: float) -> Banded:
        """The system of data weights ``w`` (read, not kept), named by ``key``."""
        system = self._held.get(key)
        if system is None:
            system = _roll_system(w.copy(), fps)
            self._held.put(key, system, 7 * len(w))
        return system


def _pivots(heel: np.ndarray, toe_only: np.ndarray, stances) -> _Pivots:
    pivot_to, pivot_from, groups = [], [], []
    for s, e in stances:
        frames = np.arange(s, e + 1)
        heel_frames = frames[heel[s : e + 1]]
        toe_frames = frames[toe_only[s : e + 1]]
        if len(toe_frames) == 0:
            continue
        if len(heel_frames):
            d = np.abs(heel_frames[None] - toe_frames[:, None])
            pivot_to.append(toe_frames)
            pivot_from.append(heel_frames[d.argmin(1)])
        else:
            groups.append(toe_frames)
    empty = np.zeros(0, int)
    return _Pivots(
        np.concatenate(pivot_to) if pivot_to else empty,
        np.concatenate(pivot_from) if pivot_from else empty,
        tuple(groups),
    )


def _stance_frames(planted: np.ndarray, stances) -> _StanceFrames:
    sizes = np.array([e - s + 1 for s, e in stances], dtype=int)
    return _StanceFrames(
        np.flatnonzero(planted),
        np.repeat(np.arange(len(stances)), sizes),
        np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int),
        sizes,
    )


def _within_stances(stances, n: int) -> np.ndarray | None:
    if n < 2:
        return None
    both = np.zeros(n - 1, dtype=bool)
    for s, e in stances:
        both[s:e] = True
    return both


def _partial_pin(past: float, second: float) -> float:
    """The ease's data weight on the frame just off a stance whose true edge lies ``past``
    (0..1) of the way to it: a spring as stiff as the ease's second-difference weight
    ``second`` times past / (1 − past) — none for an edge on the planted frame, a pin for
    one on the frame itself. At 24 fps a toe-off falls up to 1/24 s after the last planted
    frame; released there, the target ran ahead of the foot's 120 fps path by the ankle's
    speed over that time (cmu_02_01: 1.6 cm one frame after toe-off, stride swing 1.29
    instead of 1.34)."""
    return second * past / max(1.0 - past, 1e-6)


def _pivot_weights(planted: np.ndarray, edges: np.ndarray, fps: float) -> np.ndarray:
    """(F,) 1 on a foot's planted frames (a roll turns it about its toe), eased to 0 in the
    air over the roll's own smoothing (_roll_system: a roll there turns it about its
    ankle), within [0, 1]. Eased from the stances' true ``edges`` (S, 2) (fractional
    frames, Contacts.stance_edges): where they lie between frames, solved on GRID_HZ and
    read at the frames (at 24 fps a toe-off falls up to 1/24 s after the last planted
    frame; eased from that frame, the pivot reached the ankle that much early)."""
    n = len(planted)
    if not planted.any():
        return np.zeros(n)
    frames = np.flatnonzero(planted)
    on_grid = np.all(np.abs(edges - np.round(edges)) <= 1e-9)
    if on_grid or fps >= GRID_HZ or n < 2:
        mask, rate = planted, fps
    else:
        rate = GRID_HZ
        t = np.arange(round((n - 1) * rate / fps) + 1) * (fps / rate)  # in frames
        mask = np.zeros(len(t), dtype=bool)
        for a, b in edges:
            mask |= (t >= a - 1e-9) & (t <= b + 1e-9)
    system = _roll_system(np.where(mask, ROLL_HEEL_W, 1.0), rate)
    out = np.clip(system.solve(mask.astype(float)[:, None]).ravel(), 0.0, 1.0)
    if mask is not planted:
        out = np.interp(np.arange(n), t, out)
    out[frames] = 1.0
    return out


def _edge_neighbours(stances, edges, n: int) -> list[tuple[int, float]]:
    """(frame, past) per stance end whose true edge lies beyond its planted frame: the
    frame just off the stance on that side, and how far toward it the edge lies (0..1]."""
    out = []
    for (s, e), (a, b) in zip(stances, edges, strict=True):
        if s - a > 1e-9 and s > 0:
            out.append((s - 1, min(s - a, 1.0)))
        if b - e > 1e-9 and e < n - 1:
            out.append((e + 1, min(b - e, 1.0)))
    return out


def _foot_plan(f: Foot, contacts: Contacts, source: Motion, fps: float) -> _FootPlan:
    # the reference's world rotations of the knee and ankle only (a long clip makes them
    # per joint, not the body's)
    Rg, pg = source.joint_pieces("rotations_fl"), source.positions_fl()
    planted = contacts.mask(f.name)
    heel = contacts.mask(f.name, "heel")
    stances = contacts.intervals(f.name)
    ease = None
    edges = np.array(contacts.stance_edges(f.name), dtype=float).reshape(-1, 2)
    if planted.any():
        w = np.where(planted, 1e6, 0.0)
        second = seconds_to_weight(EASE_S, fps, 2)
        for n, a in _edge_neighbours(stances, edges, len(w)):
            w[n] = max(w[n], _partial_pin(a, second))
        ease = Banded(w, second, 1e-3 * seconds_to_weight(EASE_S, fps, 1), 1.0)
    leg = pg[:, f.ankle] - pg[:, f.hip]
    knee = hinge_limits(source, f)
    first = np.array([st for st, _ in stances], dtype=int)
    axis = matvec_fl(Rg[f.knee][..., first], np.repeat(knee.hinge[:, None], len(first), 1))
    hip, mid, end = (pg[:, j, first] for j in (f.hip, f.knee, f.ankle))
    return _FootPlan(
        planted=planted,
        stances=stances,
        edges=edges,
        pivots=_pivots(heel, contacts.mask(f.name, "toe") & ~heel, stances),
        heel=heel,
        toe_only=planted & ~heel,
        nearest_planted=_nearest_true(planted),
        roll_ease=_roll_system(np.where(heel, ROLL_HEEL_W, 1.0), fps),
        pivot=_pivot_weights(planted, edges, fps),
        stance_frames=_stance_frames(planted, stances),
        ease=ease,
        ankle_R=Rg[f.ankle],  # the reference's piece; _Prepared keeps its stack
        stretch=np.sqrt(dot_fl(leg, leg)),
        leg_vector=leg,
        both=_within_stances(stances, contacts.n_frames),
        knee=knee,
        landing_flexion=flexion_of_fl(hip, mid, end, axis),
        firsts=first,
        lasts=np.array([e for _, e in stances], dtype=int),
    )


@dataclass(frozen=True)
class _Rolled:
    """One foot rolled (_Solver._roll)."""

    target: np.ndarray  # (F, 3) ankle target
    foot_R: np.ndarray  # (3, 3, F) foot orientation
    toe_vec: np.ndarray  # (F, 3)
    span: tuple[int, int]  # the frames it turns within (a roll of +0 is R = I: outside)
    R: np.ndarray  # (3, 3, n) the roll's rotation on those frames
    roll: np.ndarray  # (F,) radians
    wanted: np.ndarray  # (F,) the least roll that reaches, before its smoothing
    reach: _RollReach  # what it read of its unrolled targets: the second pass reads it again


class _RollReach:
    """What a foot's roll (_Solver._roll) reads of its unrolled targets, whatever the
    allowance: made in the plan's first roll pass and read again in its second, which rolls
    the same targets for what the drop leaves (each value made as in the first pass, frame
    by frame: the same bits)."""

    def __init__(self, target, toe_vec, toe, toe_need):
        self.target, self.toe_vec = target, toe_vec  # (F, 3) each: what it was made for
        self.toe = toe  # (T,) the toe-only frames
        self.toe_need = toe_need  # (T,) the leg's need there, unrolled
        self._k: np.ndarray | None = None
        self.whole_need: np.ndarray | None = None  # (F,) the leg's need, once asked for
        self._grid: tuple[np.ndarray, np.ndarray] | None = None  # (T,) mask, (A, n) need
        self._edge: tuple[np.ndarray, np.ndarray] | None = None

    def axes(self, plan: _FootPlan, up: int) -> np.ndarray:
        """(F, 3) the roll's axes: a foot in the air rolls about the axis of its nearest
        planted frame (pointing down after toe-off, its own would be ill-defined and flip)."""
        if self._k is None:
            back = -self.toe_vec  # toe point → ankle
            self._k = _unit_rows(_cross_up(_rows(back, plan.nearest_planted), up))
        return self._k

    def grid_need(self, solver: _Solver, f: Foot, rolls: np.ndarray, delta) -> np.ndarray:
        """(A, n) the leg's need on the toe-only frames ``rolls`` ((T,) mask) with the foot
        rolled by each angle of the grid about its toe point; the columns of an earlier
        call's where it covered those frames."""
        held = self._grid
        if held is not None and not (rolls & ~held[0]).any():
            return held[1][:, rolls[held[0]]]
        frames = self.toe[rolls]
        toe_vec = _rows(self.toe_vec, frames)
        pivot = _rows(self.target, frames) + toe_vec
        back = -toe_vec  # toe point → ankle
        k = _rows(self.axes(solver.prep.foot[f.name], solver.up), frames)
        rolled = pivot + rotate_about(back, k, _ROLL_ANGLES[:, None])
        need = solver._leg_need(f, rolled, delta, frames)
        self._grid = (rolls, need)
        return need

    def edge(self, solver: _Solver, f: Foot, delta) -> tuple[np.ndarray, np.ndarray]:
        """_Solver._edge_roll's frames and need, made once."""
        if self._edge is None:
            self._edge = solver._edge_roll(f, self, delta)
        return self._edge


class _Prepared:
    """The reference's and the contacts' share of a solve (per-foot plans, the root's and the
    envelope's factored smoothing systems), kept between calls: the window rectifies every
    slider change against the same original and contacts."""

    def __init__(self, source: Motion, contacts: Contacts, feet, fps: float):
        self.source = weakref.ref(source)
        self.contacts = weakref.ref(contacts)
        self.feet, self.fps = feet, fps
        n = contacts.n_frames
        positions = source.positions_fl()  # no world rotations whole
        self.foot = {f.name: _foot_plan(f, contacts, source, fps) for f in feet}
        #: (L, F) 1.0 on each foot's planted frames, the feet in order
        self.planted = np.array([self.foot[f.name].planted for f in feet], dtype=float)
        self.planted.setflags(write=False)
        #: (3, 3, L, F) the reference's ankle orientations, the feet side by side
        self.ankles_R = np.stack([self.foot[f.name].ankle_R for f in feet], axis=2)
        self.ankles_R.setflags(write=False)
        # each plan's a view of the stack, not the reference's own piece: those are kept only
        # while held (a long clip's world rotations), and both were 0.19x the channels
        for i, f in enumerate(feet):
            self.foot[f.name] = replace(self.foot[f.name], ankle_R=self.ankles_R[:, :, i])
        self.root_c, self.root_g_ref = self._root_terms(feet, contacts.up_index, positions, n)
        moving = travelling(source, feet).astype(float) if n > 1 else np.zeros(n)
        #: (F − 1,) 1 on frame pairs where the reference travels (0 standing, ½ between)
        self.travelling = (moving[1:] + moving[:-1]) / 2
        self.root = None
        if n >= 3:
            w = np.zeros(n)
            w[0] = 1.0  # pin the start: the clip begins where it did
            second = seconds_to_weight(ROOT_SMOOTH_S, fps, 2) * 1e-2
            self.root = Banded(w, second, 0.0, 1e-9, self.root_c)
        self.envelope_second = seconds_to_weight(DROP_SMOOTH_S / 3, fps, 2)
        self.envelope = Banded(np.full(n, 1e-3), self.envelope_second)
        #: the drop the reference itself would need (_Solver._own_need), once asked for
        self.own_need: np.ndarray | None = None
        self._elbows: tuple | None = None
        pelvis = find_roles(source).pelvis or 0
        path = np.array(positions[:, pelvis].T)
        path[:, contacts.up_index] = 0.0
        #: (F, 3) the reference pelvis's path on the ground (its up component zero)
        self.pelvis_path = path
        self.leg_size = max(
            (float(np.mean(plan.stretch)) for plan in self.foot.values()), default=1.0
        )

    def _root_terms(self, feet, up: int, pg: np.ndarray, n: int):
        """Per frame pair, how many feet are within a stance, and the sum of their ankles'
        horizontal steps in the reference (what the root solve keeps still)."""
        horiz = [a for a in range(3) if a != up]
        c = np.zeros(max(n - 1, 0))
        g_ref = np.zeros((max(n - 1, 0), 2), order="F")  # as np.diff(...).T: one layout
        for f in feet:
            both = self.foot[f.name].both
            if both is not None:
                c += both
                g_ref += both[:, None] * np.diff(pg[horiz, f.ankle], axis=1).T
        return c, g_ref

    def elbows(self) -> tuple[tuple, tuple[HingeLimits, ...]]:
        """The reference's arms and their elbows' hinge limits, found once."""
        if self._elbows is None:
            source = self.source()
            assert source is not None  # a solve holds its reference
            arms = tuple(find_roles(source).arms)
            limits = tuple(hinge_limits(source, (a.shoulder, a.elbow, a.wrist)) for a in arms)
            self._elbows = (arms, limits)
        return self._elbows

    def matches(self, source, contacts, feet, fps) -> bool:
        return (
            self.source() is source
            and self.contacts() is contacts
            and self.feet == feet
            and self.fps == fps
        )


_PREPARED: list[_Prepared] = []  # newest first
_PREPARED_KEEP = 4


def _prepared(source: Motion, contacts: Contacts, feet, fps: float) -> _Prepared:
    # an entry whose reference or contacts are gone can never match: let its plans go (a
    # caller passing no contacts detects new ones per call, and held 4 dead plans)
    _PREPARED[:] = [e for e in _PREPARED if e.source() is not None and e.contacts() is not None]
    for entry in list(_PREPARED):
        if entry.matches(source, contacts, feet, fps):
            return entry
    entry = _Prepared(source, contacts, feet, fps)
    _PREPARED.insert(0, entry)
    del _PREPARED[_PREPARED_KEEP:]
    return entry


# -- the fast solver ----------------------------------------------------------------------


class _Given:
    """Called, the array it was given (the dense path's knees, kept as they were made)."""

    def __init__(self, value: np.ndarray):
        self.value = value

    def __call__(self) -> np.ndarray:
        return self.value


class _KneesWorld:
    """The knees' new global rotations (3, 3, L, F) under the new hips ``hip_G``, made again
    on every call from what the solve keeps anyway (the same arithmetic: the same values):
    FK's one step where the knee hangs from the hip, else through the joints between hip and
    knee (twists) as the edit has them."""

    def __init__(self, parents, hips, knees, world_R, hip_G, knee_local):
        self.parents, self.hips, self.knees = parents, list(hips), list(knees)
        self.world_R, self.hip_G, self.knee_local = world_R, hip_G, knee_local
        self._shared: weakref.ref | None = None  # the stack a reader still holds a knee of

    def stacked(self) -> np.ndarray:
        knee_parents = [self.parents[j] for j in self.knees]
        above = _carried_down(self.world_R, self.hips, knee_parents, self.hip_G)
        return matmul_fl(above, self.knee_local)

    def joint(self, i: int):
        """What gives the ``i``-th knee's (3, 3, F) when called (read-only): a view of one
        stack of every leg's, shared by the reads made while a reader holds one of them (a
        read of the result's positions asks for each knee: one stack, not one per knee)."""

        def knee() -> np.ndarray:
            stack = None if self._shared is None else self._shared()
            if stack is None:
                stack = self.stacked()
                stack.setflags(write=False)
                self._shared = weakref.ref(stack)
            return stack[:, :, i]

        return knee


def _carried_down(world_R, tops: list, lows: list, tops_G: np.ndarray) -> np.ndarray:
    """(3, 3, L, F) the new global rotations of ``lows`` when ``tops`` turn to ``tops_G``
    (3, 3, L, F): ``tops_G`` where each low is its top, else through the joints between
    them (twists) as the edit has them (``world_R``, its global rotations)."""
    if lows == tops:
        return tops_G
    between = matmul_fl(_stacked(world_R, tops), _stacked(world_R, lows), True)
    return matmul_fl(tops_G, between)


class _Solver:
    def __init__(
        self,
        edited: Motion,
        source: Motion,
        contacts: Contacts,
        feet: tuple[Foot, ...],
        limits: bool = True,
    ):
        self.edited, self.source, self.contacts, self.feet = edited, source, contacts, feet
        self.limits = limits
        self.roll = True
        self.land_along_swing = True
        #: per rolled foot: the frames it turns within, the roll there (3, 3, n), its orientation
        self.rolls: dict[Foot, tuple[tuple[int, int], np.ndarray, np.ndarray]] = {}
        self._reaches: dict[str, np.ndarray] = {}
        self._bones: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self._moved_joints: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._same: np.ndarray | None = None  # _same_legs, once made
        self._offsets: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # _planted_offsets'
        self._toe_local: dict[str, np.ndarray] = {}  # _toe_vec_fl's toe point in the ankle
        #: _smooth_window's solves of this plan, by (plan, window, tol): (values, result)
        self._windows: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        self.up = contacts.up_index
        self.horiz = [a for a in range(3) if a != self.up]
        self.fps = edited.fps
        self.prep = _prepared(source, contacts, feet, self.fps)
        # per joint, frames last (3, 3, F) / (3, F): the legs' few joints are all a solve
        # reads, so the edited clip's whole arrays are never assembled
        self.local_R = edited.joint_pieces("local_rotations_fl")
        self.local_t = edited.joint_pieces("local_translations_fl")
        self.world_R = edited.joint_pieces("rotations_fl")
        self.world_p = edited.joint_pieces("positions_fl")
        root_columns = edited.skeleton.position_columns[0]
        self.movable = np.array([a in root_columns for a in range(3)])  # root axes

    @cached_property
    def joints(self) -> Joints:
        """The edited clip's joints one by one, frames first (the optimizer's view)."""
        return Joints(self.edited)

    def _position(self, j: int) -> np.ndarray:  # (F, 3) view
        return self.world_p[j].T

    def solve(self, mode: str = "fast") -> RectifyResult:
        shift, targets, foot_R, anchors = self.plan()
        known: dict[int, np.ndarray] | None = None
        later = None
        rebuilt: dict | None = {} if _compact(self.edited) else None
        if mode == "optimize":
            first = {k: np.moveaxis(v, -1, 0) for k, v in foot_R.items()}
            shift, local = optimize(self, shift, targets, first)
            local = {j: np.moveaxis(M, 0, -1) for j, M in local.items()}
            del first
        else:
            known = {}
            # the hips' and ankles' local rotations only feed the channels: made if asked for
            local, later = self._ik_parts(shift, targets, foot_R, known, rebuilt)
        local.update(self._flat_toes())
        # the plan's foot orientations and rolls are in the joints' rotations now: let go
        # before the elbows and the result are made (a long clip's peak: 0.3x the channels)
        del targets, foot_R
        self.rolls = {}
        if self.limits:  # the elbows too: an arm edit must not hyperextend them either
            arms, limits = self.prep.elbows()
            elbows = limited_hinges(self.edited, self.source, arms, limits=limits)
            local.update({j: np.moveaxis(M, 0, -1) for j, M in elbows.items()})
        motion = _motion_with(self.edited, shift, local, known, later, rebuilt)
        pts = np.array([a[2] for a in anchors]).reshape(-1, 3)
        return RectifyResult(motion, pts, [a[0] for a in anchors], [a[1] for a in anchors])

    def plan(self):
        """Root shift (F, 3), ankle targets (F, 3) and foot orientations (3, 3, F) per foot,
        and anchors."""
        foot_R = self._foot_orientations()
        toe_vec = {f.name: self._toe_vec_fl(f, foot_R[f.name]).T for f in self.feet}
        delta = self._root_offset() * self.movable[self.horiz]
        moves: dict[str, np.ndarray] = {}
        if self.land_along_swing:
            landed, carry = self._landings(toe_vec, delta)
            if landed:
                carry *= self.movable[self.horiz]
                delta = delta + carry
                moves = self._anchor_moves(landed, carry)
        targets, anchors = {}, []
        for f in self.feet:
            target, foot_anchors = self._ankle_targets(f, toe_vec[f.name], delta, moves.get(f.name))
            targets[f.name] = target
            anchors += foot_anchors
        self.rolls = {}
        unrolled = dict(targets), dict(foot_R), dict(toe_vec)
        first: dict[str, _Rolled] = {}
        if self.roll:
            allowance = self._same_legs() * self._own_need()
            first = self._roll_feet(targets, toe_vec, foot_R, delta, allowance)
        drop = self._root_drop(targets, delta, toe_vec) * self.movable[self.up]
        if first:
            # The drop serves the reach no roll gives (a roll at its limit): with the hips
            # that low, the feet roll only for what is left, never more than without it
            # (rolled for the whole reach and then lowered, a planted leg came out shorter
            # than its target's distance: the hop's knee bent 34 degrees against the edit's
            # 7 before a toe-first landing, the jog's 32 against the original's 0 at toe-off)
            targets, foot_R, toe_vec = (dict(d) for d in unrolled)
            lowered = allowance + np.maximum(drop, 0.0)
            self._roll_feet(targets, toe_vec, foot_R, delta, lowered, first)
        del first  # both passes made: let their leg needs go (a long clip's)
        # frames last ((3, F) transposed), as the joints' pieces it moves: no mixed layouts
        shift = np.empty((self.edited.n_frames, 3), order="F")
        for k, a in enumerate(self.horiz):
            shift[:, a] = delta[:, k]
        shift[:, self.up] = -drop
        if self.limits:
            shift += self._within_reach(targets, shift)
        return shift, targets, foot_R, anchors

    def _within_reach(self, targets, shift) -> np.ndarray:
        """(F, 3) the root moved, smoothly, where a planted knee would otherwise have to
        fold past the original's own range to reach its anchor (or the other leg would
        over-stretch): the drop is vertical and serves the farther leg, so on a wide
        stance it folded the nearer one (the idle clip: 8 degrees). The body shifts
        toward the farther foot instead (posture.reach_offsets), eased over EASE_S. Where
        the legs are the reference's, a miss is the reference's own (it slid): left alone,
        as the drop leaves it, so an unedited clip keeps its hips."""
        edited = 1.0 - self._same_legs()
        if edited.max(initial=0.0) < 1e-9:  # an unedited clip: nothing to move
            return np.zeros_like(shift)
        hips = np.stack([self.world_p[f.hip].T + shift for f in self.feet])  # (L, F, 3)
        target = np.stack([targets[f.name] for f in self.feet])
        dist = _row_norms(target - hips)
        plans = [self.prep.foot[f.name] for f in self.feet]
        shortest = np.stack(
            [self._length_at(f, p.knee.high) for f, p in zip(self.feet, plans, strict=True)]
        )
        longest = np.maximum(np.stack([self._leg_reach(f) for f in self.feet]), dist)
        move = reach_offsets(hips, target, shortest, longest, self.prep.planted, self.movable)
        move *= edited[:, None]
        big = np.abs(move) > 1e-9 * self.prep.leg_size
        pinned = _any_rows(big)  # any axis
        if not pinned.any():
            return move
        return np.stack([self._eased(move[:, a], pinned) for a in range(3)], axis=1)

    def _flat_toes(self) -> dict[int, np.ndarray]:
        """Local rotations (3, 3, F) of the toe joints of rolled feet: the toes keep the
        world orientation they had before the roll (flat on the ground, the foot bending at
        the ball)."""
        feet = [f for f in self.rolls if f.toe_joint != f.ankle]
        if not feet:
            return {}
        rolled = np.stack([self.rolls[f][2] for f in feet], axis=2)
        unrolled = rolled.copy()
        for i, f in enumerate(feet):
            at, R = slice(*self.rolls[f][0]), self.rolls[f][1]
            unrolled[:, :, i, at] = matmul_fl(R, rolled[:, :, i, at], transpose_a=True)
        flat = matmul_fl(unrolled, _stacked(self.local_R, [f.toe_joint for f in feet]))
        toes = matmul_fl(rolled, flat, transpose_a=True)
        return {f.toe_joint: toes[:, :, i] for i, f in enumerate(feet)}

    # 1. foot orientation
    def _foot_orientations(self) -> dict[str, np.ndarray]:
        """Per foot (3, 3, F): the original's on contact frames, eased into the edited."""
        ankles = [f.ankle for f in self.feet]
        edited = _stacked(self.world_R, ankles)  # (3, 3, L, F)
        want = self.prep.ankles_R
        corr = log_fl(matmul_fl(want, np.swapaxes(edited, 0, 1)))  # (3, L, F)
        eased = np.stack([self._ease(corr[:, i].T, f.name).T for i, f in enumerate(self.feet)], 1)
        out = matmul_fl(exp_fl(eased), edited)
        return {f.name: out[:, :, i] for i, f in enumerate(self.feet)}

    def _ease(self, values: np.ndarray, foot: str) -> np.ndarray:
        """Values (F, k) kept on the foot's planted frames, eased smoothly to zero away."""
        ease = self.prep.foot[foot].ease
        if ease is None:
            return np.zeros_like(values)
        return ease.solve(values)

    def _toe_vec_fl(self, f: Foot, foot_R: np.ndarray) -> np.ndarray:
        """(3, F) toe point − ankle under the target foot orientation (3, 3, F)."""
        offset = np.asarray(f.toe_offset, dtype=float)
        if f.toe_joint == f.ankle:
            return matvec_fl(foot_R, np.broadcast_to(offset[:, None], (3, foot_R.shape[-1])))
        local = self._toe_local.get(f.name)  # the edit's own toe joint: the same every time
        if local is None:
            toe = f.toe_joint
            local = self.local_t[toe] + matvec_fl(self.local_R[toe], offset[:, None])
            self._toe_local[f.name] = local
        return matvec_fl(foot_R, local)

    def _toe_vectors(self, f: Foot, foot_R: np.ndarray) -> np.ndarray:
        """(F, 3) toe vectors of foot orientations (F, 3, 3) (the optimizer's layout)."""
        return self._toe_vec_fl(f, np.moveaxis(foot_R, 0, -1)).T

    def _planted_offsets(self, f: Foot, toe_vec: np.ndarray) -> np.ndarray:
        """(F, 3) ankle-to-anchor offset on planted frames (a pivot about the toe)."""
        kept = self._offsets.get(f.name)  # the landings and the targets ask for the same
        if kept is not None and kept[0] is toe_vec:
            return kept[1]
        offset = np.zeros(toe_vec.shape)  # anchor = ankle + offset on planted frames
        pivots = self.prep.foot[f.name].pivots
        offset[pivots.to] = _rows(toe_vec, pivots.to) - _rows(toe_vec, pivots.frm)
        for toe_frames in pivots.groups:
            offset[toe_frames] = toe_vec[toe_frames] - toe_vec[toe_frames].mean(axis=0)
        offset.setflags(write=False)
        self._offsets[f.name] = (toe_vec, offset)
        return offset

    # 2. root travel
    def _root_offset(self) -> np.ndarray:
        """Horizontal root offset: planted points move as they did in the original.

        Only the slide the edit *added* goes into the root (an unedited clip keeps its
        path); what the original itself slid is taken out by the IK on the anchors. (The
        pivot offsets are the same on both clips, so they drop out of the difference.)
        And only while the reference travels (posture.travelling): standing, swaying or
        turning on the spot, the slide an edit adds to a foot is a change of pose that the
        leg takes (the OptiTrack clip turns 230 degrees on the spot with feet the edit put
        27 cm forward; travelling that sweep took its root 80 cm off the edit's path).
        """
        n = self.edited.n_frames
        prep = self.prep
        if prep.root is None:
            return np.zeros((n, 2))
        g = prep.root_g_ref.copy(order="K")
        for f in self.feet:
            both = prep.foot[f.name].both
            assert both is not None  # the root solve exists only for clips of 3+ frames
            g -= both[:, None] * np.diff(self.world_p[f.ankle][self.horiz], axis=1).T
        g *= prep.travelling[:, None]
        return self._stopped(prep.root.solve(np.zeros((n, 2)), prep.root_c[:, None] * g))

    def _stopped(self, delta: np.ndarray) -> np.ndarray:
        """The root offset (F, 2) brought to rest after the last planted frame, over
        ROOT_SMOOTH_S: nothing constrains it there, and the smooth solve carries on at its
        last speed (22 s after the OptiTrack clip's last stance, 60 cm). Before the first,
        the pinned start already holds it still."""
        covered = np.flatnonzero(self.prep.root_c > 0)
        if len(covered) == 0 or covered[-1] + 2 >= len(delta):
            return delta
        last = covered[-1] + 1  # the last frame a planted foot constrains
        tau = max(ROOT_SMOOTH_S * self.fps, 1.0)
        after = np.arange(1, len(delta) - last)[:, None]
        speed = delta[last] - delta[last - 1]
        out = delta.copy(order="K")
        out[last + 1 :] = delta[last] + speed * tau * (1.0 - np.exp(-after / tau))
        return out

    # 3–4. anchors and ankle targets
    def _ankle_targets(self, f: Foot, toe_vec: np.ndarray, delta: np.ndarray, moves=None):
        """(F, 3) the foot's ankle targets and its anchors. ``moves``: (S, 3) horizontal
        moves of its stances' anchors (_landings), or None."""
        ankle = self._moved(f.ankle, delta)
        plan = self.prep.foot[f.name]
        want = ankle.copy(order="K")  # its layout (frames last): no transposing copies
        anchors = []
        heel_h = self.contacts.heights[(f.name, "heel")]
        toe_h = self.contacts.heights[(f.name, "toe")]
        frames, stance = plan.stance_frames.frames, plan.stance_frames.stance
        if len(frames):
            means, planted_offset, pivot = self._stance_means(f, toe_vec, ankle)
            if moves is not None:
                means += moves
                means[:, self.up] = self.contacts.ground_height(means)
            floor = means[stance, self.up]
            _set_rows(want, frames, _rows(means, stance) - planted_offset)
            want[frames, self.up] = floor + heel_h
            # A pivoting foot: the toe on the ground, the ankle above it.
            at = frames[pivot]
            want[at, self.up] = floor[pivot] + toe_h - toe_vec[at, self.up]
            self._partial_wants(f, want, toe_vec, means, frames, pivot)
            anchors = [(f.name, se, a) for se, a in zip(plan.stances, means, strict=True)]
        eased = ankle + self._ease(want - ankle, f.name)
        _set_rows(eased, frames, _rows(want, frames))  # the planted frames
        return self._above_ground(f, eased, toe_vec), anchors

    def _partial_wants(self, f, want, toe_vec, means, frames, pivot) -> None:
        """(in place) On the frame just off each stance whose true edge lies past its
        planted frame (partially pinned in the ease: _partial_pin), ``want`` (F, 3) the
        planted target carried on: the anchor under a planted heel, the ankle about the
        planted toe on the toe alone (``pivot`` per planted frame of ``frames``)."""
        plan = self.prep.foot[f.name]
        heel_h = self.contacts.heights[(f.name, "heel")]
        toe_h = self.contacts.heights[(f.name, "toe")]
        n = len(want)
        for k, ((s, e), (a, b)) in enumerate(zip(plan.stances, plan.edges, strict=True)):
            for inner, outer, past in ((s, s - 1, s - a), (e, e + 1, b - e)):
                if past <= 1e-9 or not 0 <= outer < n:
                    continue
                floor = means[k, self.up]
                if pivot[np.searchsorted(frames, inner)]:
                    want[outer] = want[inner] + toe_vec[inner] - toe_vec[outer]
                    want[outer, self.up] = floor + toe_h - toe_vec[outer, self.up]
                else:
                    want[outer] = means[k]
                    want[outer, self.up] = floor + heel_h

    def _stance_means(self, f: Foot, toe_vec: np.ndarray, ankle: np.ndarray):
        """Per stance of the foot, the mean planted point (S, 3) on the ground; per planted
        frame the ankle-to-anchor offset (n, 3) and whether the foot pivots on its toe (n,)."""
        plan = self.prep.foot[f.name]
        frames = plan.stance_frames.frames
        starts, sizes = plan.stance_frames.starts, plan.stance_frames.sizes
        planted_offset = _rows(self._planted_offsets(f, toe_vec), frames)
        points = _rows(ankle, frames) + planted_offset
        means = np.add.reduceat(points, starts, axis=0) / sizes[:, None]
        means[:, self.up] = self.contacts.ground_height(means)
        return means, planted_offset, _any_rows(planted_offset != 0)

    def _landings(self, toe_vec, delta) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """Per foot with a landing to move, the (S, 3) moves of its stances' anchors along
        the landing leg's swing (_landing_shifts), and the (F, 2) root travel that carries
        the body over them (every move in by the end of its stance): a
        foot put down farther forward is passed over by the toe-off as in the edit (else the
        step's forward swing is won at the landing and lost again at the toe-off)."""
        moves, ramps, steps = {}, np.zeros_like(delta), np.zeros_like(delta)
        # over a short stance, as slowly as the hips' drop (a 0.1 s stance carried 7 cm
        # made the body lurch: 1.2x the edit's jitter)
        longest = round(DROP_SMOOTH_S * self.fps)
        for f in self.feet:
            plan = self.prep.foot[f.name]
            frames = plan.stance_frames.frames
            if not len(frames):
                continue
            ankle = self._moved(f.ankle, delta)
            means, _, pivot = self._stance_means(f, toe_vec[f.name], ankle)
            landing = frames[plan.stance_frames.starts]  # the stances' first frames
            lift = np.where(
                pivot[plan.stance_frames.starts],
                self.contacts.heights[(f.name, "toe")] - toe_vec[f.name][landing, self.up],
                self.contacts.heights[(f.name, "heel")],
            )
            move = self._landing_shifts(f, delta, ankle, means[:, self.up] + lift)
            if not move.any():
                continue
            moves[f.name] = move
            for k in np.flatnonzero(move.any(axis=1)):
                s, e = plan.stances[k]
                e = min(max(e, s + longest), len(steps) - 1)
                m = move[k, self.horiz]
                ramps[s:e] += _passing(e - s)[:, None] * m
                steps[e] += m  # and the whole move from frame e on
        return moves, ramps + np.cumsum(steps, axis=0)

    def _anchor_moves(self, moves, carry) -> dict[str, np.ndarray]:
        """Per foot, (S, 3) the moves of its anchors from their stances' mean planted points
        with the root ``carry`` (F, 2) in: each anchor where its landing put it (``moves``)
        with the carry as it was at the landing (the body, carried on during the stance,
        passes over the foot; a planted foot does not travel with it)."""
        out = {}
        for f in self.feet:
            plan = self.prep.foot[f.name]
            frames = plan.stance_frames.frames
            if not len(frames):
                continue
            move = np.array(moves.get(f.name, np.zeros((len(plan.stances), 3))))
            starts, sizes = plan.stance_frames.starts, plan.stance_frames.sizes
            mean_carry = np.add.reduceat(_rows(carry, frames), starts, axis=0) / sizes[:, None]
            move[:, self.horiz] += carry[frames[starts]] - mean_carry
            out[f.name] = move
        return out

    def _landing_shifts(self, f: Foot, delta, ankle, height) -> np.ndarray:
        """(S, 3) horizontal moves of the stances' anchors: where the edit holds a landing foot
        above its planted ``height`` (S,) at the first frame of its stance, the foot comes down
        along the leg's own swing — the hip and thigh as they are, the knee opening toward the
        reference's flexion at that landing — instead of straight down, so a step the edit
        lengthened keeps its knee and thigh forward. The move is where the opening ankle first
        meets that height (the lowest it comes, if it does not), along the direction the
        reference's pelvis travels over the stance and only forward (a knee folded past a right
        angle opens the foot backwards and aside first: cmu_131_01 kneels at 160 degrees), at
        most LANDING_REACH legs; zero for a step the edit did not lengthen, where the knee is no
        more bent than the reference's (an unedited clip), for a stance the clip opens with,
        where the foot is already down, or where the reference does not travel (standing or
        turning on the spot, the body is not carried over a foot: posture.travelling)."""
        plan = self.prep.foot[f.name]
        landing = plan.firsts
        out = np.zeros((len(landing), 3))
        hip = self._moved(f.hip, delta)[landing]
        knee = self._moved(f.knee, delta)[landing]
        at = ankle[landing]
        axis = matvec_fl(
            self.world_R[f.knee][:, :, landing],
            np.repeat(plan.knee.hinge[:, None], len(landing), 1),
        ).T
        flex = flexion_of_fl(hip.T, knee.T, at.T, axis.T)
        opening = flex - plan.landing_flexion
        above = at[:, self.up] - height
        legs = self.prep.leg_size
        tol = 1e-6 * legs
        moving = np.zeros(len(landing), dtype=bool)
        later = landing > 0
        moving[later] = self.prep.travelling[landing[later] - 1] > 0
        go = np.flatnonzero(moving & (opening > 1e-9) & (above > tol))
        if len(go) == 0:
            return out
        grid = _LANDING_GRID
        lower = at[go] - knee[go]
        swung = knee[go] + rotate_about(lower, axis[go], -grid * opening[go])  # (G, n, 3)
        gap = swung[..., self.up] - height[go]
        met = (gap <= 0).any(axis=0)
        u = np.where(met, _crossing(grid[:, 0], gap), grid[gap.argmin(axis=0), 0])
        moved = knee[go] + rotate_about(lower, axis[go], -u * opening[go]) - at[go]
        path = self.prep.pelvis_path  # (F, 3) on the ground
        ends = plan.lasts[go]
        travel = _unit_rows(path[ends] - path[landing[go]])
        ahead = np.clip(np.einsum("na,na->n", moved, travel), 0.0, LANDING_REACH * legs)
        # only a step the edit lengthened: its foot ahead of the hip farther than the
        # reference's (cmu_131_01 lands one kneeling step 15 cm shorter, knee at 160°)
        longer = at[go] - hip[go] - plan.leg_vector[:, landing[go]].T
        ahead *= np.einsum("na,na->n", longer, travel) > 0
        out[go] = travel * ahead[:, None]
        return out

    def _above_ground(self, f: Foot, ankle: np.ndarray, toe_vec: np.ndarray) -> np.ndarray:
        ground = self.contacts.ground_height
        heel_floor = ground(ankle) + self.contacts.heights[(f.name, "heel")]
        toe = ankle + toe_vec
        toe_floor = ground(toe) + self.contacts.heights[(f.name, "toe")]
        lift = np.maximum(
            0.0, np.maximum(heel_floor - ankle[:, self.up], toe_floor - toe[:, self.up])
        )
        out = ankle.copy(order="K")  # its layout: the targets stay frames last
        out[:, self.up] += lift
        return out

    # 5. root height
    def _root_drop(self, targets, delta, toe_vec=None) -> np.ndarray:
        """Lowered only for the stretch the edit added.

        Where the reference's own legs fall short of its anchors (it slid or floated
        there), that shortfall is its own: on frames where the edited legs are the
        reference's, it is taken off the need (weighted by how alike the legs are), so an
        unedited clip keeps its hips; where the edit changed the legs, the full need.
        """
        need = self._need(targets, delta, toe_vec)
        need = np.maximum(need - self._same_legs() * self._own_need(), 0.0)
        drop = self._upper_envelope(need) if need.any() else need
        rise = self._rise(targets, delta) if self.limits else None
        if rise is not None and rise.any():  # a knee at its limit cannot fold further
            drop = drop - self._upper_envelope(rise)
        return drop

    def _rise(self, targets, delta) -> np.ndarray:
        """(F,) how far the root must come UP for the planted legs to reach down to their
        targets with the knees no more bent than their limits allow, ≥ 0."""
        rise = np.zeros(self.edited.n_frames)
        for f in self.feet:
            plan = self.prep.foot[f.name]
            shortest = self._length_at(f, plan.knee.bounds()[1] - plan.knee.margin / 2)
            d = targets[f.name] - self._hip_at(f, delta)
            lowest = np.sqrt(np.maximum(shortest**2 - self._horiz2(d), 0.0))  # least hip height
            leg = np.maximum(lowest + d[:, self.up], 0.0)
            rise = np.maximum(rise, np.where(plan.planted, leg, 0.0))
        return rise

    def _same_legs(self) -> np.ndarray:
        """(F,) 1 where the edited legs (hip → ankle) are the reference's, → 0 as they
        part by SAME_LEGS of the leg's length."""
        if self._same is None:  # asked for three times a plan
            d2 = np.zeros(self.edited.n_frames)
            for f in self.feet:
                leg = self.prep.foot[f.name].leg_vector
                diff = self.world_p[f.ankle] - self.world_p[f.hip] - leg
                d2 += dot_fl(diff, diff)
            self._same = np.exp(d2 * (-1.0 / (SAME_LEGS * self.prep.leg_size) ** 2))
            self._same.setflags(write=False)
        return self._same

    def _own_need(self) -> np.ndarray:
        """(F,) the reference's own _need at its anchors (kept with the reference's work):
        the reference against itself, its own foot orientations, no root offset."""
        prep = self.prep
        own = prep.own_need
        if own is None:
            solver = _Solver(self.source, self.source, self.contacts, self.feet)
            delta = np.zeros((self.edited.n_frames, 2))
            targets, toe_vec = {}, {}
            for f in self.feet:
                toe_vec[f.name] = solver._toe_vec_fl(f, prep.foot[f.name].ankle_R).T
                targets[f.name] = solver._ankle_targets(f, toe_vec[f.name], delta)[0]
            own = solver._need(targets, delta, toe_vec)
            own.setflags(write=False)
            prep.own_need = own
        return own

    def _need(self, targets, delta, toe_vec=None) -> np.ndarray:
        """(F,) how far the root must come down for the planted legs to reach, ≥ 0 (a
        swinging leg that falls short of its eased target just passes a little higher).

        The need peaks at a stance's edges, where the hip is farthest from the anchor; at
        24 fps a stance's first and last frames fall up to a frame inside its true edges
        (Contacts.stance_edges), where a jogging body is 10 cm farther on: the need there
        is taken onto the stance's first and last frames, so the drop does not depend on
        the frame rate. ``toe_vec``: per foot (F, 3), the targets' toe vectors."""
        need = np.zeros(self.edited.n_frames)
        for f in self.feet:
            leg = self._leg_need(f, targets[f.name], delta)
            need = np.maximum(need, np.where(self.prep.foot[f.name].planted, leg, 0.0))
            tv = None if toe_vec is None else toe_vec[f.name]
            frames, at_edges = self._edge_need(f, targets[f.name], delta, tv)
            np.maximum.at(need, frames, at_edges)
        return need

    def _edge_need(self, f: Foot, target: np.ndarray, delta: np.ndarray, toe_vec=None):
        """The stances' first and last frames (n,) whose true edges lie between frames, and
        _leg_need at those edges (n,): the hip and its reach interpolated there; the target
        planted as on the stance's own frame there (off the stance it is the eased swing's:
        at 24 fps a toe-off's next frame is 3 cm up) — the anchor under a planted heel, and
        on the toe alone the toe kept where it is planted, the foot turned on toward its
        orientation on the next frame off the stance (``toe_vec`` (F, 3), the toe vectors
        of the targets; without them the stance frame's target)."""
        plan = self.prep.foot[f.name]
        frames = np.array(plan.stances, dtype=int).reshape(-1)
        t = plan.edges.reshape(-1)
        off = np.abs(t - frames) > 1e-9
        n = len(target)
        if not off.any() or n < 2:
            return frames[:0], np.zeros(0)
        frames, t = frames[off], t[off]
        at_hip = _at_times(self._hip_at(f, delta), t)
        at_reach = _at_times(self._leg_reach(f), t)
        at_target = target[frames]
        if toe_vec is not None:
            toe = ~plan.heel[frames]
            k, out = frames[toe], np.clip(np.where(t < frames, frames - 1, frames + 1), 0, n - 1)
            u = np.abs(t - frames)[toe, None]
            v = toe_vec[k] * (1.0 - u) + toe_vec[out[toe]] * u
            v *= np.linalg.norm(toe_vec[k], axis=-1, keepdims=True) / np.maximum(
                np.linalg.norm(v, axis=-1, keepdims=True), 1e-12
            )
            at_target = at_target.copy()
            at_target[toe] = target[k] + toe_vec[k] - v
        return frames, self._stretch_need(at_target - at_hip, at_reach)

    def _leg_need(self, f: Foot, target: np.ndarray, delta: np.ndarray, frames=None):
        """(F,) how far one leg's hip must come down for its ankle to reach ``target``
        (F, 3), ≥ 0 (only the ``frames``, an index, when given: target (..., n, 3)). As far
        as the original stretched that leg, at least REACH_MARGIN of its length; with joint
        limits on, no straighter than the original's own knee ever was (a leg held at its
        limit cannot follow its target)."""
        hip = self._hip_at(f, delta)
        reach = self._leg_reach(f)
        if frames is not None:
            hip, reach = _rows(hip, frames), reach[frames]
        return self._stretch_need(target - hip, reach)

    def _stretch_need(self, d: np.ndarray, reach: np.ndarray) -> np.ndarray:
        """(...,) how far a hip must come down to reach hip → target vectors d (..., 3)
        with a leg of length ``reach``, ≥ 0."""
        allowed = np.sqrt(np.maximum(reach**2 - self._horiz2(d), 0.0))
        return np.maximum(d[..., self.up] * -1.0 - allowed, 0.0)

    def _horiz2(self, d: np.ndarray) -> np.ndarray:
        """(...,) squared horizontal length of vectors d (..., 3)."""
        a, b = self.horiz
        return d[..., a] ** 2 + d[..., b] ** 2

    def _hip_at(self, f: Foot, delta: np.ndarray) -> np.ndarray:
        """(F, 3) the foot's hip moved by the root offset ``delta`` (F, 2), read-only."""
        return self._moved(f.hip, delta)

    def _moved(self, j: int, delta: np.ndarray) -> np.ndarray:
        """(F, 3) joint j moved by the root offset ``delta`` (F, 2), read-only: kept for the
        solve (every step of one plan gets the same offset)."""
        kept = self._moved_joints.get(j)
        if kept is not None and kept[0] is delta:
            return kept[1]
        p = np.array(self._position(j))
        for k, a in enumerate(self.horiz):  # a column at a time: no fancy index per frame
            p[:, a] += delta[:, k]
        p.setflags(write=False)
        self._moved_joints[j] = (delta, p)
        return p

    def _leg_reach(self, f: Foot) -> np.ndarray:
        """(F,) the hip → ankle distance a planted leg may stretch to (see _leg_need)."""
        reach = self._reaches.get(f.name)
        if reach is None:
            full = self._reach(f)
            plan = self.prep.foot[f.name]
            reach = np.minimum(np.maximum(REACH_MARGIN * full, plan.stretch), 0.999 * full)
            if self.limits:
                reach = np.minimum(reach, self._length_at(f, plan.knee.low))
            self._reaches[f.name] = reach
        return reach

    # 4b. foot roll
    def _roll_feet(self, targets, toe_vec, foot_R, delta, allowance, before=None):
        """(in place) Each foot's targets, toe vectors (F, 3) and orientations rolled
        (_roll), kept in self.rolls; returns each rolled foot's _Rolled. ``before``: per
        foot, an earlier roll of the same targets, the most it may roll on each frame."""
        self.rolls = {}
        out = {}
        for f in self.feet:
            last = None if before is None else before.get(f.name)
            if before is not None and last is None:
                continue  # it did not roll before: it does not now
            rolled = self._roll(
                f, targets[f.name], toe_vec[f.name], foot_R[f.name], delta, allowance, last
            )
            if rolled is not None:
                targets[f.name], foot_R[f.name], toe_vec[f.name] = (
                    rolled.target,
                    rolled.foot_R,
                    rolled.toe_vec,
                )
                self.rolls[f] = (rolled.span, rolled.R, rolled.foot_R)
                out[f.name] = rolled
        return out

    def _roll(self, f: Foot, target, toe_vec, foot_R, delta, allowance, before=None):
        """The foot rolled heel → toe about its toe point where the leg would otherwise need
        the hips lower than ``allowance`` (F,) (the reference's own shortfall): a longer step
        reaches by lifting the heel, not by crouching. The roll (radians, (F,)) is the least
        that reaches, smoothed like the root drop, at most ROLL_MAX_DEG and the roll
        ``before`` (a _Rolled of the same targets; it stands where it wanted the same).

        Planted, the foot turns about its toe point; off the ground there is nothing to
        turn about, and turning about the toe there lifted the ankle and brought the leg
        forward (the jog: the trailing knee 1 cm forward after toe-off, where the smoothed
        roll lasts on): the pivot moves to the ankle over the roll's own ease
        (_FootPlan.pivot), so the ankle target stays continuous, and the ankle lifts only
        where the turned toe would go into the ground.

        Returns the _Rolled foot, None when it need not roll."""
        plan = self.prep.foot[f.name]
        reach = self._roll_reach(f, target, toe_vec, delta) if before is None else before.reach
        # the heel stays down while it is planted; the foot rolls where the original's is up
        # (the leg's need read on those frames alone)
        toe = reach.toe
        excess = reach.toe_need - allowance[toe]
        rolls = excess > 0
        frames = toe[rolls]
        if len(frames) == 0 or not self._short_anywhere(f, reach, delta, allowance, excess):
            return None
        k = reach.axes(plan, self.up)
        # The least roll that reaches, on a grid of angles (A,) × those frames.
        angles = _ROLL_ANGLES
        need = reach.grid_need(self, f, rolls, delta) - allowance[frames]
        wanted = np.zeros(len(target))
        wanted[frames] = _crossing(angles, need)
        edge, edge_need = reach.edge(self, f, delta)
        if len(edge):
            np.maximum.at(wanted, edge, _crossing(angles, edge_need - allowance[edge]))
        if before is not None and np.array_equal(wanted, before.wanted):
            return before  # the drop does not reach where it rolls: the same roll
        roll = np.minimum(self._smooth_above(wanted, plan), angles[-1])
        if before is not None:
            roll = np.minimum(roll, before.roll)
        # Turned only over the span of frames it rolls (a few windows): outside it the roll
        # is +0, R = I, and I·v, I·M and v − I·v are v, M and +0 (the turned toe, the foot
        # and the ankle as they were); inside it, every frame as on the whole clip
        turning = np.flatnonzero((roll != 0) | np.signbit(roll))  # a -0 keeps its own sine
        span = (int(turning[0]), int(turning[-1]) + 1) if len(turning) else (0, 0)
        at = slice(*span)
        R = axis_angle_fl(np.ascontiguousarray(k[at].T), roll[at], _cos_sin(roll[at]))
        turned = np.array(toe_vec, order="K")
        turned[at] = matvec_fl(R, toe_vec[at].T).T
        # about the toe planted (the ankle at toe − R·(toe − ankle)), the ankle in the air;
        # + 0.0 outside the span: target + pivot · (+0)'s values (a -0 comes out +0)
        ankle = target + 0.0
        ankle[at] = target[at] + plan.pivot[at, None] * (toe_vec[at] - turned[at])
        target = self._above_ground(f, ankle, turned)
        rolled_R = np.array(foot_R)
        rolled_R[:, :, at] = matmul_fl(R, foot_R[:, :, at])
        return _Rolled(target, rolled_R, turned, span, R, roll, wanted, reach)

    def _roll_reach(self, f: Foot, target, toe_vec, delta) -> _RollReach:
        """What _roll reads of a foot's targets whatever the allowance, made in a plan's first
        pass (the second rolls the same unrolled targets: it reads the first's _Rolled.reach)."""
        plan = self.prep.foot[f.name]
        toe = np.flatnonzero(plan.toe_only)
        return _RollReach(target, toe_vec, toe, self._leg_need(f, _rows(target, toe), delta, toe))

    def _edge_roll(self, f: Foot, reach: _RollReach, delta):
        """The toe-only stance ends (n,) whose true edges lie between frames, and the leg's
        need (A, n) at those edges for each roll angle (_edge_need's hip, reach and target
        there: the toe where it is planted, the foot turned on toward the next frame's):
        the least roll that reaches is taken onto those frames, as the drop takes the need
        there, so the roll a toe-off asks for does not depend on the frame rate (at 24 fps
        the last planted frame falls up to a frame before it and asked for less)."""
        plan = self.prep.foot[f.name]
        target, toe_vec = reach.target, reach.toe_vec
        n = len(target)
        frames = np.array(plan.stances, dtype=int).reshape(-1)
        t = plan.edges.reshape(-1)
        keep = (np.abs(t - frames) > 1e-9) & plan.toe_only[frames]
        if not keep.any() or n < 2:
            return frames[:0], np.zeros((len(_ROLL_ANGLES), 0))
        frames, t = frames[keep], t[keep]
        out = np.clip(np.where(t < frames, frames - 1, frames + 1), 0, n - 1)
        u = np.abs(t - frames)[:, None]
        v = toe_vec[frames] * (1.0 - u) + toe_vec[out] * u
        v *= np.linalg.norm(toe_vec[frames], axis=-1, keepdims=True) / np.maximum(
            np.linalg.norm(v, axis=-1, keepdims=True), 1e-12
        )
        pivot = target[frames] + toe_vec[frames]  # the planted toe point
        k = _rows(reach.axes(plan, self.up), frames)  # the roll's axes there, made once
        rolled = pivot + rotate_about(-v, k, _ROLL_ANGLES[:, None])  # (A, n, 3)
        hip = _at_times(self._hip_at(f, delta), t)
        return frames, self._stretch_need(rolled - hip, _at_times(self._leg_reach(f), t))

    def _short_anywhere(self, f: Foot, reach: _RollReach, delta, allowance, toe_excess) -> bool:
        """Whether the leg falls short of its targets by more than rounding on any frame
        (the roll's condition), the toe-only frames' ``toe_excess`` read first."""
        limit = 1e-9 * self.prep.leg_size
        if (toe_excess > limit).any():
            return True
        if reach.whole_need is None:
            reach.whole_need = self._leg_need(f, reach.target, delta)
        return bool((reach.whole_need - allowance > limit).any())

    def _upper_envelope(self, need: np.ndarray) -> np.ndarray:
        """A smooth curve at or above ``need``: a banded solve, re-pinned where it dips under.

        A plain moving maximum has corners that show as a bob in the hips; this touches the
        peaks and passes over the valleys with a continuous second derivative.
        """
        from scipy.ndimage import gaussian_filter1d, maximum_filter1d

        # Widen the peaks first, so the pinned solve has room to pass over the slopes.
        width = max(3, round(DROP_SMOOTH_S * self.fps) | 1)
        need = np.maximum(
            gaussian_filter1d(
                maximum_filter1d(need, width, mode="nearest"), width / 4, mode="nearest"
            ),
            need,
        )
        second = self.prep.envelope_second
        system = self.prep.envelope
        w = system.w.copy()
        tol = 1e-4 * max(float(need.max()), 1e-9)
        floor, pin = need - tol, 1e2 * second**0.5  # the re-pinning's, made once
        for i in range(ENVELOPE_PASSES):
            if i:
                drop = system.solve_reweighted(w, need[:, None]).ravel()
            else:
                drop = system.solve_column(need)
            if i == ENVELOPE_PASSES - 1:
                break  # no pass left to re-pin for
            under = drop < floor
            if not under.any():
                break
            w[under] += pin
        return np.maximum(drop, need)

    def _bones2(self, f: Foot) -> tuple[np.ndarray, np.ndarray]:
        """(F,) squared hip → knee and knee → ankle distances (twist joints between them
        included: on Daz or MakeHuman rigs the knee's parent is a thigh twist)."""
        bones = self._bones.get(f.name)
        if bones is None:
            p = self.world_p
            thigh, shin = p[f.knee] - p[f.hip], p[f.ankle] - p[f.knee]
            bones = self._bones[f.name] = (dot_fl(thigh, thigh), dot_fl(shin, shin))
        return bones

    def _length_at(self, f: Foot, flexion: float) -> np.ndarray:
        """(F,) hip → ankle distance with the knee at ``flexion`` (radians) in its plane."""
        a2, b2 = self._bones2(f)
        return np.sqrt(a2 + b2 + 2 * np.sqrt(a2 * b2) * np.cos(min(max(flexion, 0.0), np.pi)))

    def _reach(self, f: Foot) -> np.ndarray:
        a2, b2 = self._bones2(f)
        thigh, shin = np.sqrt(a2), np.sqrt(b2)
        return thigh + shin

    # 6. IK
    def _smooth_above(self, values: np.ndarray, plan: _FootPlan) -> np.ndarray:
        """(F,) a smooth curve at or above ``values`` (F,) ≥ 0, eased to 0 elsewhere and held
        near 0 (weight ROLL_HEEL_W) on the foot's heel frames: a banded solve re-pinned where
        it dips under, like the root drop's.

        A foot rolls on a few frames: the curve is solved on windows around them
        (_roll_windows), the clip's other frames exactly 0 (the whole clip's solve has them
        within ROLL_EDGE of its peak: the smoothing dies out exponentially away from the
        rolling frames, within frames across a planted heel)."""
        n = len(values)
        out = np.zeros(n)
        rolling = np.flatnonzero(values)
        if len(rolling) == 0:
            return out
        tol = 1e-4 * max(float(values.max()), 1e-9)
        edge = ROLL_EDGE * float(values.max())
        tau = EASE_S * self.fps
        queue = _roll_windows(rolling, max(round(ROLL_PAD_S * self.fps), 4), n)
        done: dict[tuple[int, int], np.ndarray] = {}
        while queue:
            start, stop = queue.pop(0)
            part = self._window_solved(values, plan, start, stop, tol)
            left = np.abs(part[:2]).max() if start > 0 else 0.0
            right = np.abs(part[-2:]).max() if stop < n else 0.0
            if max(left, right) <= edge:
                done[start, stop] = part
                continue
            # it dies out at least e-fold per EASE_S: that far again, and then some
            if left > edge:
                start = max(start - max(int(tau * (np.log(left / edge) + 4)), 1), 0)
            if right > edge:
                stop = min(stop + max(int(tau * (np.log(right / edge) + 4)), 1), n)
            # a window grown into its neighbours is solved with them (they are coupled)
            near = [w for w in (*done, *queue) if w[0] <= stop and w[1] >= start]
            start = min([start, *(w[0] for w in near)])
            stop = max([stop, *(w[1] for w in near)])
            done = {w: p for w, p in done.items() if not (w[0] <= stop and w[1] >= start)}
            queue = [(start, stop), *(w for w in queue if not (w[0] <= stop and w[1] >= start))]
        for (start, stop), part in done.items():
            out[start:stop] = part
        return np.maximum(out, values)

    def _window_solved(self, values, plan: _FootPlan, start: int, stop: int, tol: float):
        """_smooth_window's, the second roll pass reading the first's where the window, its
        tolerance and its values are the same (the drop changed the need elsewhere)."""
        key = (id(plan), start, stop, tol)
        held = self._windows
        bits = np.ascontiguousarray(values[start:stop]).view(np.int64)  # -0 is not +0
        seen = held.get(key)
        if seen is not None and (seen[0] == bits).all():
            return seen[1]
        part = self._smooth_window(values, plan, start, stop, tol)
        held[key] = (bits.copy(), part)
        return part

    def _smooth_window(self, values, plan: _FootPlan, start: int, stop: int, tol: float):
        """_smooth_above's re-pinned solve on the frames start:stop alone (free ends there)."""
        second = seconds_to_weight(EASE_S, self.fps, 1) ** 2 / 16
        whole = start == 0 and stop == len(values)
        systems = plan.roll_systems
        key: tuple = (start, stop)
        w = plan.roll_ease.w[start:stop]
        system = plan.roll_ease if whole else systems.get(key, w, self.fps)
        w = w.copy()
        values, free = values[start:stop], ~plan.heel[start:stop]
        floor, pin = values - tol, 1e2 * second**0.5  # the re-pinning's, made once
        out = values
        for i in range(ENVELOPE_PASSES):
            if i:
                system = systems.get(key, w, self.fps)
            out = system.solve_column(values)
            if i == ENVELOPE_PASSES - 1:
                break  # no pass left to re-pin for
            under = (out < floor) & free
            if not under.any():
                break
            w[under] += pin
            key = (*key, np.packbits(under).tobytes())  # the frames pinned, pass by pass
        return out

    def _eased(self, values: np.ndarray, pinned: np.ndarray) -> np.ndarray:
        """(F,) ``values`` on the ``pinned`` frames, eased to zero over EASE_S elsewhere
        (an overdamped banded solve), each free stretch kept between zero and the pinned
        values on either side of it: where the solve leaves that range, those frames are
        pinned at its bound and the solve repeated. It leaves it near a free clip end,
        which continues a steep pinned edge's slope (the cut jog's knee, 9 frames from a
        limit at the clip's start, was straightened 26 degrees there and its toe went 3.5
        mm into the ground), and between a steep edge and pins of the other sign (13
        degrees more straightening before that knee reached its limit at frame 130: its
        toe 2.2 mm into the ground)."""
        first = seconds_to_weight(EASE_S, self.fps, 1)
        w = np.where(pinned, 1e6, 0.0)
        y = np.where(pinned, values, 0.0)
        low, high = _brackets(values, pinned)
        tol = 1e-6 * max(float(np.abs(values).max(initial=0.0)), 1e-12)
        for _ in range(ENVELOPE_PASSES):
            out = Banded(w, first * first / 16, first, 1.0).solve(y[:, None]).ravel()
            bound = np.minimum(np.maximum(out, low), high)
            past = (w == 0) & (np.abs(out - bound) > tol)
            if not past.any():
                break
            w[past], y[past] = 1e6, bound[past]
        out[pinned] = values[pinned]
        return out

    def _eased_limit(self, flex: np.ndarray, limits, planted) -> np.ndarray:
        """(L, F) the change that puts flexions (L, F) inside their joint limits, eased in
        and out over EASE_S: a fast knee crosses a limit's soft shoulder within a frame, a
        corner the eye (and the jitter metric) sees. Exact on the frames past the limit;
        none on the other planted frames (per leg, (F,) bool: the foot stays on its anchor);
        re-pinned where the easing itself crossed the other bound."""
        change = np.zeros_like(flex)
        for i in range(len(flex)):
            pinned = np.array(planted[i], dtype=bool)
            want = np.zeros(flex.shape[1])
            for _ in range(3):
                now = flex[i] + change[i]
                miss = limit_flexions(now[None], [limits[i]])[0] - now
                bad = np.abs(miss) > 1e-6
                if not bad.any():
                    break
                want[bad] = change[i, bad] + miss[bad]
                pinned |= bad
                change[i] = self._eased(want, pinned)
        return change

    def _floors(self, target: np.ndarray, hip: np.ndarray, foot_R) -> np.ndarray:
        """(L, F) the lowest ankle height allowed (heel and toe over the ground at their
        planted heights, the foot at its target orientation), from each hip (3, L, F)."""
        out = np.empty(target.shape[1:])
        c, up = self.contacts, self.up
        for i, f in enumerate(self.feet):
            ankle = target[:, i].T
            toe_vec = self._toe_vec_fl(f, foot_R[f.name]).T
            heel = c.ground_height(ankle) + c.heights[(f.name, "heel")]
            toe = c.ground_height(ankle + toe_vec) + c.heights[(f.name, "toe")] - toe_vec[:, up]
            out[i] = np.maximum(heel, toe) - hip[up, i]
        return out

    def ik(self, shift, targets, foot_R) -> dict[int, np.ndarray]:
        """ik_fl with frames first: foot orientations and the result (F, 3, 3)."""
        last = {k: np.moveaxis(v, 0, -1) for k, v in foot_R.items()}
        return {j: np.moveaxis(M, -1, 0) for j, M in self.ik_fl(shift, targets, last).items()}

    def ik_fl(self, shift, targets, foot_R, known=None) -> dict[int, np.ndarray]:
        """New local rotations of each leg's hip, knee and ankle (joint → (3, 3, F)), both
        legs in one vectorised solve; foot orientations (3, 3, F). ``known``: a dict to
        receive the new global rotations of those joints."""
        local, later = self._ik_parts(shift, targets, foot_R, known)
        return {**local, **later()}

    def _ik_parts(self, shift, targets, foot_R, known=None, rebuilt=None):
        """ik_fl's knees' local rotations, and a function giving the hips' and ankles'
        (from the global rotations, which go into ``known`` as there). ``rebuilt``: a dict
        to receive, for the knees, what gives their global rotations when called (a long
        result keeps that, not the arrays; ``later`` then rebuilds them too)."""
        parents = self.edited.skeleton.parents
        hips = [f.hip for f in self.feet]
        knees = [f.knee for f in self.feet]
        ankles = [f.ankle for f in self.feet]
        hip, knee, ankle = (_stacked_moved(self.world_p, js, shift) for js in (hips, knees, ankles))
        knee_G = _stacked(self.world_R, knees)  # (3, 3, L, F)
        plans = [self.prep.foot[f.name] for f in self.feet]
        axis_local = np.stack([plan.knee.hinge for plan in plans], axis=1)  # (3, L)
        axis = np.einsum("abkf,bk->akf", knee_G, axis_local)
        target = np.stack([targets[f.name].T for f in self.feet], axis=1)
        limit = floor = None
        if self.limits:
            floor = (self.up, self._floors(target, hip, foot_R))
            flex = flexion_of_fl(hip, knee, ankle, axis)  # (L, F), the edited knees
            knee_limits = [plan.knee for plan in plans]
            planted = [plan.planted for plan in plans]

            def limit(bend):
                return bend + self._eased_limit(flex + bend, knee_limits, planted)

        swing, bend, _, cos_bend, sin_bend = _two_bone_ik_fl(
            hip, knee, ankle, target, axis, reached=False, limit=limit, floor=floor
        )
        world_R = self.world_R  # the closures below hold arrays and pieces, not the solver
        hip_G = matmul_fl(swing, _stacked(world_R, hips))
        bend_R = axis_angle_fl(axis_local[:, :, None], bend, (cos_bend, sin_bend))
        knee_local = matmul_fl(_stacked(self.local_R, knees), bend_R)
        knees_world = _KneesWorld(parents, hips, knees, world_R, hip_G, knee_local)
        new_knee_G = knees_world.stacked()
        feet_R = np.stack([foot_R[f.name] for f in self.feet], axis=2)
        out = {f.knee: knee_local[:, :, i] for i, f in enumerate(self.feet)}
        if known is not None:
            for i, f in enumerate(self.feet):
                known[f.hip] = hip_G[:, :, i]
                known[f.knee] = new_knee_G[:, :, i]
                known[f.ankle] = feet_R[:, :, i]
        if rebuilt is not None:  # a long result: the knees' rebuilt when read (0.19x a pair)
            knees_G = knees_world.stacked
            rebuilt.update({f.knee: knees_world.joint(i) for i, f in enumerate(self.feet)})
        else:
            knees_G = _Given(new_knee_G)
        del new_knee_G
        feet = self.feet

        def later() -> dict[int, np.ndarray]:
            parent_G = _stacked(world_R, [parents[j] for j in hips])
            hip_local = matmul_fl(parent_G, hip_G, transpose_a=True)
            above = _carried_down(world_R, knees, [parents[f.ankle] for f in feet], knees_G())
            ankle_local = matmul_fl(above, feet_R, True)
            rest = {}
            for i, f in enumerate(feet):
                rest[f.hip] = hip_local[:, :, i]
                rest[f.ankle] = ankle_local[:, :, i]
            return rest

        return out, later
