"""Spacetime rectification (paper §4): repair the feet of an edited clip.

Contacts come from the original clip. Fast mode, in order:

1. Foot orientation: on contact frames the original's (the foot rolls as it did), elsewhere
   the edited one, the correction eased in and out by a banded least-squares solve.
2. Root travel: the horizontal root offset δ(t) that makes the planted points still — the
   velocity of each planted point plus δ̇ is driven to zero, δ kept smooth (banded solve).
   Longer steps therefore travel farther instead of sliding.
3. Anchors: one per stance, the mean planted position after the root offset, on the
   ground plane; a toe-only contact pivots about the toe point of the same stance.
4. Ankle targets: the anchors on contact frames, the edited ankle plus a smoothly eased
   offset elsewhere (banded solve with the contact frames pinned), then lifted above the
   ground on every frame.
5. Root height: lowered, smoothly, where a planted leg would have to over-stretch more
   than the reference's own leg does at its anchors (on frames where the legs are the
   reference's; an unedited clip keeps its hips).
6. Analytic two-bone IK on every frame (eqapp.core.feet.ik), the ankle set to the target foot
   orientation; channels written back through motion_from_local (continuous Euler).

Everything that depends only on the reference clip and its contacts (masks, stances,
pivots, the factored smoothing systems) is kept between calls in a small cache keyed on the
identity of the reference Motion and the Contacts object (both immutable; held weakly):
the window rectifies every slider change against the same pair. The legs are solved
together, components first and frames last (vectorised, no per-frame Python).

``mode="optimize"`` refines the root and leg rotations of the fast result with a spacetime
least-squares solve (eqapp.core.feet.optimize): closest to the edited motion and smooth,
the anchors, floors and knee limits as heavy residuals.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..motion.motion import Motion, motion_from_local
from ..motion.roles import Foot, find_feet
from ..motion.rotations import euler_from_entries
from ..motion.units import guess_units
from .banded import Banded, seconds_to_weight
from .contacts import Contacts, detect_contacts
from .ik import (
    REACH_MARGIN,
    _two_bone_ik_cm,
    axis_angle_cm,
    cross_cm,
    dot_cm,
    knee_hinge,
    matmul_cm,
    matvec_cm,
)

# Smoothing time constants (seconds): how quickly corrections ease in and out.
ROOT_SMOOTH_S = 0.08
EASE_S = 0.12
DROP_SMOOTH_S = 0.3
ENVELOPE_PASSES = 4  # re-pinning passes: 12 move the hips < 0.2 mm more, at 3x the cost
SAME_LEGS = 0.01  # of the leg's length: legs this far from the reference's count as edited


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
) -> Motion:
    """The edited clip with its feet planted where the reference's (original's) were."""
    return solve_rectify(edited, reference, contacts, mode, feet).motion


def solve_rectify(
    edited: Motion,
    reference: Motion | None = None,
    contacts: Contacts | None = None,
    mode: str = "fast",
    feet=None,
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
    return _Solver(edited, source, contacts, feet).solve(mode)


# -- a few joints of a clip, frames first --------------------------------------------------


class _Joints:
    """Single joints' (F, 3, 3) rotations and (F, 3) translations/positions, taken from a
    clip's cached frames-last transforms (computed once if missing), not the whole body."""

    def __init__(self, motion: Motion):
        self._arrays = {
            "L": motion._local_R_cm(),
            "T": motion._local_t_cm(),
            **dict(zip("GP", motion._forward_cm(), strict=True)),
        }
        self._memo: dict[tuple[str, int], np.ndarray] = {}

    def _get(self, kind: str, j: int) -> np.ndarray:
        value = self._memo.get((kind, j))
        if value is None:
            value = np.ascontiguousarray(np.moveaxis(self._arrays[kind][..., j, :], -1, 0))
            self._memo[(kind, j)] = value
        return value

    def L(self, j: int) -> np.ndarray:  # local rotation (F, 3, 3)
        return self._get("L", j)

    def T(self, j: int) -> np.ndarray:  # local translation (F, 3)
        return self._get("T", j)

    def G(self, j: int) -> np.ndarray:  # global rotation (F, 3, 3)
        return self._get("G", j)

    def P(self, j: int) -> np.ndarray:  # global position (F, 3)
        return self._get("P", j)


def _log_cm(R: np.ndarray) -> np.ndarray:
    """(3, ...) rotation vectors of rotations (3, 3, ...); scipy only near a half turn."""
    v = 0.5 * np.stack([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    s = np.sqrt(dot_cm(v, v))
    theta = np.arctan2(s, c)
    out = v * np.where(s > 1e-12, theta / np.maximum(s, 1e-300), 1.0)
    far = c < -0.9  # within ~25° of a half turn the skew part loses precision
    if far.any():
        out[:, far] = Rotation.from_matrix(np.moveaxis(R[:, :, far], -1, 0)).as_rotvec().T
    return out


def _exp_cm(v: np.ndarray) -> np.ndarray:
    """(3, 3, ...) rotations of rotation vectors (3, ...)."""
    angle = np.sqrt(dot_cm(v, v))
    safe = np.where(angle > 0, angle, 1.0)
    x_axis = np.array([1.0, 0.0, 0.0]).reshape(3, *([1] * angle.ndim))
    axis = np.where(angle > 0, v / safe, x_axis)
    return axis_angle_cm(axis, angle)


def _descendants(parents: np.ndarray, joints) -> np.ndarray:
    """The joints and all their descendants, in file (parents-first) order."""
    hit = np.zeros(len(parents), dtype=bool)
    hit[list(joints)] = True
    for j, p in enumerate(parents):
        if p >= 0 and hit[p]:
            hit[j] = True
    return np.flatnonzero(hit)


def _forward_some(parents, local_R, t, Rg, pg, joints, known=None) -> None:
    """Forward kinematics in place, frames last ((3, 3, J, F), (3, J, F)), for ``joints``
    (parents first); ``local_R(j)`` gives joint j's (3, 3, F) local rotation, ``known``
    (joint → (3, 3, F)) global rotations already at hand. The other joints' globals are
    taken as they are."""
    known = known or {}
    for j in joints:
        p = parents[j]
        if p < 0:
            Rg[:, :, j] = local_R(j)
            pg[:, j] = t[:, j]
            continue
        A = Rg[:, :, p]
        if j in known:
            Rg[:, :, j] = known[j]
        else:
            np.einsum("abf,bcf->acf", A, local_R(j), out=Rg[:, :, j])
        np.einsum("abf,bf->af", A, t[:, j], out=pg[:, j])
        pg[:, j] += pg[:, p]


def _copy_joints(src: np.ndarray, skip: np.ndarray) -> np.ndarray:
    """A copy of (3, 3, J, F) ``src`` with the joints ``skip`` left uninitialised."""
    out = np.empty_like(src)
    keep = np.ones(src.shape[2], dtype=bool)
    keep[skip] = False
    edges = np.diff(np.concatenate([[0], keep.astype(np.int8), [0]]))
    for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
        out[:, :, a:b] = src[:, :, a:b]
    return out


def _motion_with(
    edited: Motion,
    shift: np.ndarray,
    local: dict[int, np.ndarray],
    known: dict[int, np.ndarray] | None = None,
) -> Motion:
    """``edited`` with the root moved by ``shift`` (F, 3) and the joints of ``local``
    (joint → (3, 3, F) local rotation, frames last) turned; everything else copied unchanged.

    Only those joints' Euler channels are recomputed (nearest the edited channels). The
    output's translations and global transforms go in its cache (as the equalizer's do),
    forward kinematics redone only below the turned joints: the other joints just move with
    the root. (Its local rotations are left to be derived from the channels if asked for.)
    ``known``: new global rotations (joint → (3, 3, F)) the caller already has.
    """
    sk = edited.skeleton
    if any(len(sk.rotation_orders[j]) != 3 for j in local):
        return _motion_with_slow(edited, shift, local)
    R_cm, t_cm = edited._local_R_cm(), edited._local_t_cm()
    Rg_cm, pg_cm = edited._forward_cm()
    channels = np.array(edited.channels)
    t = t_cm.copy()
    t[:, 0] += shift.T
    for axis, column in sk.position_columns[0].items():
        channels[:, column] = t[axis, 0]
    by_order: dict[str, list[int]] = {}
    for j in local:
        by_order.setdefault(sk.rotation_orders[j], []).append(j)
    by_columns = edited.channels.T  # (C, F) view
    for order, joints in by_order.items():
        cols = np.array([sk.rotation_columns[j] for j in joints])  # (k, 3)
        first, mid, last = euler_from_entries(
            order, lambda a, b, js=joints: np.stack([local[j][a, b] for j in js])
        )  # only the five entries the angles need, (k, F) each
        angles = _nearest_euler(first, mid, last, [by_columns[cols[:, i]] for i in range(3)])
        for i in range(3):
            channels[:, cols[:, i]] = angles[i].T
    below = _descendants(sk.parents, local)
    Rg = _copy_joints(Rg_cm, below)
    pg = pg_cm + shift.T[:, None, :]
    _forward_some(
        sk.parents,
        lambda j: local[j] if j in local else R_cm[:, :, j],
        t,
        Rg,
        pg,
        below,
        known,
    )
    out = Motion._owning(sk, edited.frame_time, channels, source=edited.source)
    for key, value in (("local_t_cm", t), ("global_R_cm", Rg), ("global_p_cm", pg)):
        value.setflags(write=False)
        out._cache[key] = value
    return out


def _nearest_euler(first, mid, last, ref) -> list[np.ndarray]:
    """signals.nearest_solution with frames last: angles (k, F) in degrees and the three
    reference channels (k, F); of (a, b, c) and (a+180, 180−b, c+180), in whole turns
    nearest the reference, the closer per frame, the offset unwrapped over frames."""
    d0 = [_wrapped(first - ref[0]), _wrapped(mid - ref[1]), _wrapped(last - ref[2])]
    d1 = [
        _wrapped(first + 180.0 - ref[0]),
        _wrapped(180.0 - mid - ref[1]),
        _wrapped(last + 180.0 - ref[2]),
    ]
    cost0 = d0[0] * d0[0] + d0[1] * d0[1] + d0[2] * d0[2]
    cost1 = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
    pick = cost1 < cost0
    out = []
    for i in range(3):
        d = np.where(pick, d1[i], d0[i])
        if d.shape[-1] > 1:
            turns = np.round(np.diff(d, axis=-1) / 360.0)
            if turns.any():
                d[..., 1:] -= 360.0 * np.cumsum(turns, axis=-1)
        d += ref[i]
        out.append(d)
    return out


def _wrapped(d: np.ndarray) -> np.ndarray:
    """Degrees into [-180, 180], in place, whole turns by rounding (as signals._wrap)."""
    d -= 360.0 * np.rint(d * (1.0 / 360.0))
    return d


def _motion_with_slow(edited: Motion, shift: np.ndarray, local: dict[int, np.ndarray]) -> Motion:
    # A joint with one or two rotation channels: the general path through quaternions.
    L = np.array(edited.local_matrices())
    T = np.array(edited.local_translations())
    T[:, 0] += shift
    for j, M in local.items():
        L[:, j] = np.moveaxis(M, -1, 0)
    return motion_from_local(edited, L, T)


# -- what depends only on the reference clip and its contacts -------------------------------


class _Prepared:
    """The reference's and the contacts' share of a solve (masks, stances, pivots, factored
    smoothing systems), kept between calls: the window rectifies every slider change
    against the same original and contacts."""

    def __init__(self, source: Motion, contacts: Contacts, feet, fps: float):
        self.source = weakref.ref(source)
        self.contacts = weakref.ref(contacts)
        self.feet, self.fps = feet, fps
        n = contacts.n_frames
        up = contacts.up_index
        horiz = [a for a in range(3) if a != up]
        Rg, pg = source._forward_cm()
        self.planted, self.stances, self.pivots, self.ease = {}, {}, {}, {}
        self.ankle_R, self.own, self.stance_frames, self.both = {}, {}, {}, {}
        c = np.zeros(max(n - 1, 0))
        g_ref = np.zeros((max(n - 1, 0), 2))
        ease_second = seconds_to_weight(EASE_S, fps, 2)
        ease_first = 1e-3 * seconds_to_weight(EASE_S, fps, 1)
        for f in feet:
            planted = contacts.mask(f.name)
            heel = contacts.mask(f.name, "heel")
            toe_only = contacts.mask(f.name, "toe") & ~heel
            stances = contacts.intervals(f.name)
            pivot_to, pivot_from, pivot_groups = [], [], []
            for s, e in stances:
                frames = np.arange(s, e + 1)
                heel_frames = frames[heel[s : e + 1]]
                toe_frames = frames[toe_only[s : e + 1]]
                if len(toe_frames) == 0:
                    continue
                if len(heel_frames):
                    # The toe stays where it was under the nearest heel-planted frame.
                    d = np.abs(heel_frames[None] - toe_frames[:, None])
                    pivot_to.append(toe_frames)
                    pivot_from.append(heel_frames[d.argmin(1)])
                else:  # no heel in this stance: about the toe's mean
                    pivot_groups.append(toe_frames)
            pivots = (
                np.concatenate(pivot_to) if pivot_to else np.zeros(0, int),
                np.concatenate(pivot_from) if pivot_from else np.zeros(0, int),
                pivot_groups,
            )
            # Planted frames in order, each one's stance, and where each stance starts.
            frames = np.flatnonzero(planted)
            sizes = np.array([e - s + 1 for s, e in stances], dtype=int)
            self.stance_frames[f.name] = (
                frames,
                np.repeat(np.arange(len(stances)), sizes),
                np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int),
                sizes,
            )
            self.planted[f.name], self.stances[f.name], self.pivots[f.name] = (
                planted,
                stances,
                pivots,
            )
            if planted.any():
                w = np.where(planted, 1e6, 0.0)
                self.ease[f.name] = Banded(w, ease_second, ease_first, 1.0)
            self.ankle_R[f.name] = np.array(Rg[:, :, f.ankle])
            self.own[f.name] = np.sqrt(
                np.sum((pg[:, f.ankle] - pg[:, f.hip]) ** 2, axis=0)
            )  # how far the original stretched the leg
            if n >= 2:
                both = np.zeros(n - 1, dtype=bool)
                for s, e in stances:
                    both[s:e] = True
                self.both[f.name] = both  # frame pairs within one stance
                c += both
                g_ref += both[:, None] * np.diff(pg[horiz, f.ankle], axis=1).T
        self.root_c, self.root_g_ref = c, g_ref
        self.root = None
        if n >= 3:
            w = np.zeros(n)
            w[0] = 1.0  # pin the start: the clip begins where it did
            second = seconds_to_weight(ROOT_SMOOTH_S, fps, 2) * 1e-2
            self.root = Banded(w, second, 0.0, 1e-9, c)
        self.envelope_second = seconds_to_weight(DROP_SMOOTH_S / 3, fps, 2)
        self.envelope = Banded(np.full(n, 1e-3), self.envelope_second)
        self.own_need = None  # the drop the reference itself would need (_Solver._own_need)
        self.leg_vectors = {f.name: pg[:, f.ankle] - pg[:, f.hip] for f in feet}  # (3, F)
        self.leg_size = max(
            (float(np.mean(np.sqrt(dot_cm(v, v)))) for v in self.leg_vectors.values()),
            default=1.0,
        )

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
    for entry in list(_PREPARED):
        if entry.matches(source, contacts, feet, fps):
            return entry
    entry = _Prepared(source, contacts, feet, fps)
    _PREPARED.insert(0, entry)
    del _PREPARED[_PREPARED_KEEP:]
    return entry


# -- the fast solver ----------------------------------------------------------------------


class _Solver:
    def __init__(self, edited: Motion, source: Motion, contacts: Contacts, feet: tuple[Foot, ...]):
        self.edited, self.source, self.contacts, self.feet = edited, source, contacts, feet
        self.up = contacts.up_index
        self.horiz = [a for a in range(3) if a != self.up]
        self.fps = edited.fps
        self.prep = _prepared(source, contacts, feet, self.fps)
        self.L_cm, self.T_cm = edited._local_R_cm(), edited._local_t_cm()
        self.G_cm, self.P_cm = edited._forward_cm()
        root_columns = edited.skeleton.position_columns[0]
        self.movable = np.array([a in root_columns for a in range(3)])  # root axes

    @property
    def e(self) -> _Joints:  # frames-first joints, for the optimizer
        joints = self.__dict__.get("_e")
        if joints is None:
            joints = self.__dict__["_e"] = _Joints(self.edited)
        return joints

    def _P(self, j: int) -> np.ndarray:  # (F, 3) view
        return self.P_cm[:, j].T

    def solve(self, mode: str = "fast") -> RectifyResult:
        shift, targets, foot_R, anchors = self.plan()
        if mode == "optimize":
            from .optimize import optimize

            first = {k: np.moveaxis(v, -1, 0) for k, v in foot_R.items()}
            shift, local = optimize(self, shift, targets, first)
            local = {j: np.moveaxis(M, 0, -1) for j, M in local.items()}
            known = None
        else:
            known = {}
            local = self.ik_cm(shift, targets, foot_R, known)
        motion = _motion_with(self.edited, shift, local, known)
        pts = np.array([a[2] for a in anchors]).reshape(-1, 3)
        return RectifyResult(motion, pts, [a[0] for a in anchors], [a[1] for a in anchors])

    def plan(self):
        """Root shift (F, 3), ankle targets (F, 3) and foot orientations (3, 3, F) per foot,
        and anchors."""
        foot_R = self._foot_orientations()
        toe_vec = {f.name: self._toe_vec_cm(f, foot_R[f.name]).T for f in self.feet}
        delta = self._root_offset() * self.movable[self.horiz]
        targets, anchors = {}, []
        for f in self.feet:
            target, foot_anchors = self._ankle_targets(f, toe_vec[f.name], delta)
            targets[f.name] = target
            anchors += foot_anchors
        drop = self._root_drop(targets, delta) * self.movable[self.up]
        shift = np.zeros((self.edited.n_frames, 3))
        shift[:, self.horiz] = delta
        shift[:, self.up] = -drop
        return shift, targets, foot_R, anchors

    # 1. foot orientation
    def _foot_orientations(self) -> dict[str, np.ndarray]:
        """Per foot (3, 3, F): the original's on contact frames, eased into the edited."""
        ankles = [f.ankle for f in self.feet]
        edited = self.G_cm[:, :, ankles]  # (3, 3, L, F)
        want = np.stack([self.prep.ankle_R[f.name] for f in self.feet], axis=2)
        corr = _log_cm(matmul_cm(want, np.swapaxes(edited, 0, 1)))  # (3, L, F)
        eased = np.stack([self._ease(corr[:, i].T, f.name).T for i, f in enumerate(self.feet)], 1)
        out = matmul_cm(_exp_cm(eased), edited)
        return {f.name: out[:, :, i] for i, f in enumerate(self.feet)}

    def _ease(self, values: np.ndarray, foot: str) -> np.ndarray:
        """Values (F, k) kept on the foot's planted frames, eased smoothly to zero away."""
        ease = self.prep.ease.get(foot)
        if ease is None:
            return np.zeros_like(values)
        return ease.solve(values)

    def _toe_vec_cm(self, f: Foot, foot_R: np.ndarray) -> np.ndarray:
        """(3, F) toe point − ankle under the target foot orientation (3, 3, F)."""
        offset = np.asarray(f.toe_offset, dtype=float)
        if f.toe_joint == f.ankle:
            return matvec_cm(foot_R, np.broadcast_to(offset[:, None], (3, foot_R.shape[-1])))
        local = self.T_cm[:, f.toe_joint] + matvec_cm(self.L_cm[:, :, f.toe_joint], offset[:, None])
        return matvec_cm(foot_R, local)

    def _toe_vectors(self, f: Foot, foot_R: np.ndarray) -> np.ndarray:
        """(F, 3) toe vectors of foot orientations (F, 3, 3) (the optimizer's layout)."""
        return self._toe_vec_cm(f, np.moveaxis(foot_R, 0, -1)).T

    def _planted_offsets(self, f: Foot, toe_vec: np.ndarray) -> np.ndarray:
        """(F, 3) ankle-to-anchor offset on planted frames (a pivot about the toe)."""
        offset = np.zeros_like(toe_vec)  # anchor = ankle + offset on planted frames
        to, frm, groups = self.prep.pivots[f.name]
        offset[to] = toe_vec[to] - toe_vec[frm]
        for toe_frames in groups:
            offset[toe_frames] = toe_vec[toe_frames] - toe_vec[toe_frames].mean(axis=0)
        return offset

    # 2. root travel
    def _root_offset(self) -> np.ndarray:
        """Horizontal root offset: planted points move as they did in the original.

        Only the slide the edit *added* goes into the root (an unedited clip keeps its
        path); what the original itself slid is taken out by the IK on the anchors. (The
        pivot offsets are the same on both clips, so they drop out of the difference.)
        """
        n = self.edited.n_frames
        prep = self.prep
        if prep.root is None:
            return np.zeros((n, 2))
        g = prep.root_g_ref.copy()
        for f in self.feet:
            g -= prep.both[f.name][:, None] * np.diff(self.P_cm[self.horiz, f.ankle], axis=1).T
        return prep.root.solve(np.zeros((n, 2)), prep.root_c[:, None] * g)

    # 3–4. anchors and ankle targets
    def _ankle_targets(self, f: Foot, toe_vec: np.ndarray, delta: np.ndarray):
        offset = self._planted_offsets(f, toe_vec)
        ankle = np.array(self._P(f.ankle))
        ankle[:, self.horiz] += delta
        planted = self.prep.planted[f.name]
        want = ankle.copy()
        anchors = []
        heel_h = self.contacts.heights[(f.name, "heel")]
        toe_h = self.contacts.heights[(f.name, "toe")]
        frames, stance, starts, sizes = self.prep.stance_frames[f.name]
        if len(frames):
            points = ankle[frames] + offset[frames]
            means = np.add.reduceat(points, starts, axis=0) / sizes[:, None]
            means[:, self.up] = self.contacts.ground_height(means)
            floor = means[stance, self.up]
            want[frames] = means[stance] - offset[frames]
            want[frames, self.up] = floor + heel_h
            # A pivoting foot: the toe on the ground, the ankle above it.
            pivot = np.any(offset[frames] != 0, axis=-1)
            at = frames[pivot]
            want[at, self.up] = floor[pivot] + toe_h - toe_vec[at, self.up]
            stances = self.prep.stances[f.name]
            anchors = [(f.name, se, a) for se, a in zip(stances, means, strict=True)]
        eased = ankle + self._ease(want - ankle, f.name)
        eased[planted] = want[planted]
        return self._above_ground(f, eased, toe_vec), anchors

    def _above_ground(self, f: Foot, ankle: np.ndarray, toe_vec: np.ndarray) -> np.ndarray:
        ground = self.contacts.ground_height
        heel_floor = ground(ankle) + self.contacts.heights[(f.name, "heel")]
        toe = ankle + toe_vec
        toe_floor = ground(toe) + self.contacts.heights[(f.name, "toe")]
        lift = np.maximum(
            0.0, np.maximum(heel_floor - ankle[:, self.up], toe_floor - toe[:, self.up])
        )
        out = ankle.copy()
        out[:, self.up] += lift
        return out

    # 5. root height
    def _root_drop(self, targets, delta) -> np.ndarray:
        """Lowered only for the stretch the edit added.

        Where the reference's own legs fall short of its anchors (it slid or floated
        there), that shortfall is its own: on frames where the edited legs are the
        reference's, it is taken off the need (weighted by how alike the legs are), so an
        unedited clip keeps its hips; where the edit changed the legs, the full need.
        """
        need = self._need(targets, delta)
        need = np.maximum(need - self._same_legs() * self._own_need(), 0.0)
        return self._upper_envelope(need) if need.any() else need

    def _same_legs(self) -> np.ndarray:
        """(F,) 1 where the edited legs (hip → ankle) are the reference's, → 0 as they
        part by SAME_LEGS of the leg's length."""
        legs, size = self.prep.leg_vectors, self.prep.leg_size
        d2 = np.zeros(self.edited.n_frames)
        for f in self.feet:
            diff = self.P_cm[:, f.ankle] - self.P_cm[:, f.hip] - legs[f.name]
            d2 += dot_cm(diff, diff)
        return np.exp(d2 * (-1.0 / (SAME_LEGS * size) ** 2))

    def _own_need(self) -> np.ndarray:
        """(F,) the reference's own _need at its anchors (kept with the reference's work):
        the reference against itself, its own foot orientations, no root offset."""
        prep = self.prep
        if prep.own_need is None:
            solver = _Solver(self.source, self.source, self.contacts, self.feet)
            delta = np.zeros((self.edited.n_frames, 2))
            targets = {}
            for f in self.feet:
                toe_vec = solver._toe_vec_cm(f, prep.ankle_R[f.name]).T
                targets[f.name] = solver._ankle_targets(f, toe_vec, delta)[0]
            own = solver._need(targets, delta)
            own.setflags(write=False)
            prep.own_need = own
        return prep.own_need

    def _need(self, targets, delta) -> np.ndarray:
        """(F,) how far the root must come down for the planted legs to reach, ≥ 0."""
        n = self.edited.n_frames
        need = np.zeros(n)
        for f in self.feet:
            hip = np.array(self._P(f.hip))
            hip[:, self.horiz] += delta
            # As far as the original stretched that leg, at least REACH_MARGIN of its length.
            full = self._reach(f)
            reach = np.minimum(np.maximum(REACH_MARGIN * full, self.prep.own[f.name]), 0.999 * full)
            d = targets[f.name] - hip
            horiz2 = np.sum(d[:, self.horiz] ** 2, axis=-1)
            height = hip[:, self.up] - targets[f.name][:, self.up]
            allowed = np.sqrt(np.maximum(reach**2 - horiz2, 0.0))
            need = np.maximum(need, height - allowed)
        return np.maximum(need, 0.0)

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
        for i in range(ENVELOPE_PASSES):
            if i:
                drop = system.solve_reweighted(w, need[:, None]).ravel()
            else:
                drop = system.solve(need[:, None]).ravel()
            under = drop < need - tol
            if not under.any():
                break
            w[under] += 1e2 * second**0.5
        return np.maximum(drop, need)

    def _reach(self, f: Foot) -> np.ndarray:
        thigh = np.sqrt(dot_cm(self.T_cm[:, f.knee], self.T_cm[:, f.knee]))
        shin = np.sqrt(dot_cm(self.T_cm[:, f.ankle], self.T_cm[:, f.ankle]))
        return thigh + shin

    # 6. IK
    def ik(self, shift, targets, foot_R) -> dict[int, np.ndarray]:
        """ik_cm with frames first: foot orientations and the result (F, 3, 3)."""
        last = {k: np.moveaxis(v, 0, -1) for k, v in foot_R.items()}
        return {j: np.moveaxis(M, -1, 0) for j, M in self.ik_cm(shift, targets, last).items()}

    def ik_cm(self, shift, targets, foot_R, known=None) -> dict[int, np.ndarray]:
        """New local rotations of each leg's hip, knee and ankle (joint → (3, 3, F)), both
        legs in one vectorised solve; foot orientations (3, 3, F). ``known``: a dict to
        receive the new global rotations of those joints."""
        parents = self.edited.skeleton.parents
        hips = [f.hip for f in self.feet]
        knees = [f.knee for f in self.feet]
        ankles = [f.ankle for f in self.feet]
        move = shift.T[:, None, :]
        hip, knee, ankle = (self.P_cm[:, js] + move for js in (hips, knees, ankles))  # (3, L, F)
        knee_G = self.G_cm[:, :, knees]  # (3, 3, L, F)
        axis_local = self._hinges(hip, knee, ankle, knee_G)  # (3, L)
        axis = np.einsum("abkf,bk->akf", knee_G, axis_local)
        target = np.stack([targets[f.name].T for f in self.feet], axis=1)
        swing, bend, _, cos_bend, sin_bend = _two_bone_ik_cm(
            hip, knee, ankle, target, axis, reached=False
        )
        parent_G = self.G_cm[:, :, [parents[j] for j in hips]]
        hip_G = matmul_cm(swing, self.G_cm[:, :, hips])
        hip_local = matmul_cm(parent_G, hip_G, transpose_a=True)
        bend_R = axis_angle_cm(axis_local[:, :, None], bend, (cos_bend, sin_bend))
        knee_local = matmul_cm(self.L_cm[:, :, knees], bend_R)
        new_knee_G = matmul_cm(hip_G, knee_local)  # = swing · knee_G · bend_R
        feet_R = np.stack([foot_R[f.name] for f in self.feet], axis=2)
        ankle_local = matmul_cm(new_knee_G, feet_R, transpose_a=True)
        out = {}
        for i, f in enumerate(self.feet):
            out[f.hip] = hip_local[:, :, i]
            out[f.knee] = knee_local[:, :, i]
            out[f.ankle] = ankle_local[:, :, i]
            if known is not None:
                known[f.hip] = hip_G[:, :, i]
                known[f.knee] = new_knee_G[:, :, i]
                known[f.ankle] = feet_R[:, :, i]
        return out

    def _hinges(self, hip, knee, ankle, knee_G) -> np.ndarray:
        """Each leg's knee hinge axis (3, L) in the knee frame (ik.knee_hinge, all legs)."""
        thigh = knee - hip
        local = np.einsum("bakf,bkf->ak", knee_G, cross_cm(thigh, ankle - knee))
        size = np.sqrt(np.sum(local**2, axis=0))
        scale = np.mean(np.sqrt(dot_cm(thigh, thigh)), axis=-1) ** 2
        out = local / np.where(size > 0, size, 1.0)
        for i in np.flatnonzero(size <= 1e-6 * scale):  # legs straight all clip long
            out[:, i] = knee_hinge(
                hip[:, i].T, knee[:, i].T, ankle[:, i].T, np.moveaxis(knee_G[:, :, i], -1, 0)
            )
        return out
