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
5. Root height: lowered, smoothly, where a planted leg would have to over-stretch.
6. Analytic two-bone IK on every frame (eqapp.core.ik), the ankle set to the target foot
   orientation; channels written back through motion_from_local (continuous Euler).

``mode="optimize"`` refines the root and leg rotations of the fast result with a spacetime
least-squares solve (eqapp.core.rectify_optimize): closest to the edited motion and smooth,
the anchors, floors and knee limits as heavy residuals.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solveh_banded
from scipy.spatial.transform import Rotation

from .contacts import Contacts, detect_contacts
from .feet import Foot, find_feet
from .ik import axis_angle_matrices, knee_hinge, two_bone_ik
from .motion import Motion, motion_from_local
from .signals import euler_from_entries, nearest_solution
from .units import guess_units

# Smoothing time constants (seconds): how quickly corrections ease in and out.
ROOT_SMOOTH_S = 0.08
EASE_S = 0.12
DROP_SMOOTH_S = 0.3
ENVELOPE_PASSES = 4  # re-pinning passes: 12 move the hips < 0.2 mm more, at 3x the cost
REACH_MARGIN = 0.997  # of the leg's straight length: planted knees keep a little bend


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
        feet = find_feet(edited.skeleton, feet)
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


# -- banded least squares ---------------------------------------------------------------


def banded_smooth(
    w: np.ndarray,
    y: np.ndarray,
    second: float,
    first: float = 0.0,
    ridge: float = 1e-9,
    c: np.ndarray | None = None,
    g: np.ndarray | None = None,
) -> np.ndarray:
    """argmin_x Σ w|x − y|² + second·Σ|Δ²x|² + first·Σ|Δx|² + Σ c|Δx − g|² + ridge·Σ|x|².

    x, y: (n, k) — k independent columns sharing one pentadiagonal system (solveh_banded).
    """
    n = len(w)
    y = y.reshape(n, -1)
    diag = w + ridge
    off1 = np.zeros(n)  # off1[j] couples (j-1, j)
    off2 = np.zeros(n)  # off2[j] couples (j-2, j)
    rhs = w[:, None] * y
    cc = np.full(n - 1, first) + (0.0 if c is None else c)
    diag[:-1] += cc
    diag[1:] += cc
    off1[1:] -= cc
    if c is not None and g is not None:
        cg = c[:, None] * g.reshape(n - 1, -1)
        rhs[:-1] -= cg
        rhs[1:] += cg
    if n >= 3 and second > 0:
        diag[:-2] += second
        diag[1:-1] += 4 * second
        diag[2:] += second
        off1[1:-1] -= 2 * second
        off1[2:] -= 2 * second
        off2[2:] += second
    ab = np.vstack([off2, off1, diag])
    return solveh_banded(ab, rhs, check_finite=False)


def _seconds_to_weight(seconds: float, fps: float, order: int) -> float:
    # A smoothness weight per frame that means the same time constant at any frame rate.
    return (seconds * fps) ** (2 * order)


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


def _log(R: np.ndarray) -> np.ndarray:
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


def _exp(v: np.ndarray) -> np.ndarray:
    """(F, 3, 3) rotations of rotation vectors (F, 3)."""
    angle = np.linalg.norm(v, axis=-1)
    axis = np.where(angle[:, None] > 0, v / np.maximum(angle, 1e-300)[:, None], [1.0, 0, 0])
    return axis_angle_matrices(axis, angle)


def _descendants(parents: np.ndarray, joints) -> np.ndarray:
    """The joints and all their descendants, in file (parents-first) order."""
    hit = np.zeros(len(parents), dtype=bool)
    hit[list(joints)] = True
    for j, p in enumerate(parents):
        if p >= 0 and hit[p]:
            hit[j] = True
    return np.flatnonzero(hit)


def _forward_some(parents, local_R, t, Rg, pg, joints) -> None:
    """Forward kinematics in place, frames last ((3, 3, J, F), (3, J, F)), for ``joints``
    (parents first); ``local_R(j)`` gives joint j's (3, 3, F) local rotation. The other
    joints' globals are taken as they are."""
    for j in joints:
        p = parents[j]
        if p < 0:
            Rg[:, :, j] = local_R(j)
            pg[:, j] = t[:, j]
            continue
        A = Rg[:, :, p]
        np.einsum("abf,bcf->acf", A, local_R(j), out=Rg[:, :, j])
        np.einsum("abf,bf->af", A, t[:, j], out=pg[:, j])
        pg[:, j] += pg[:, p]


def _motion_with(edited: Motion, shift: np.ndarray, local: dict[int, np.ndarray]) -> Motion:
    """``edited`` with the root moved by ``shift`` (F, 3) and the joints of ``local``
    (joint → (F, 3, 3) local rotation) turned; everything else copied unchanged.

    Only those joints' Euler channels are recomputed (nearest the edited channels). The
    output's translations and global transforms go in its cache (as the equalizer's do),
    forward kinematics redone only below the turned joints: the other joints just move with
    the root. (Its local rotations are left to be derived from the channels if asked for.)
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
    for order, joints in by_order.items():
        M = np.stack([local[j] for j in joints], axis=1)  # (F, k, 3, 3)
        cols = np.array([sk.rotation_columns[j] for j in joints])  # (k, 3)
        first, mid, last = euler_from_entries(order, lambda a, b, M=M: M[..., a, b])
        channels[:, cols] = nearest_solution(first, mid, last, edited.channels[:, cols])
    Rg = Rg_cm.copy()
    pg = pg_cm + shift.T[:, None, :]
    turned = {j: M.transpose(1, 2, 0) for j, M in local.items()}
    _forward_some(
        sk.parents,
        lambda j: turned[j] if j in turned else R_cm[:, :, j],
        t,
        Rg,
        pg,
        _descendants(sk.parents, local),
    )
    out = Motion._owning(sk, edited.frame_time, channels, source=edited.source)
    for key, value in (("local_t_cm", t), ("global_R_cm", Rg), ("global_p_cm", pg)):
        value.setflags(write=False)
        out._cache[key] = value
    return out


def _motion_with_slow(edited: Motion, shift: np.ndarray, local: dict[int, np.ndarray]) -> Motion:
    # A joint with one or two rotation channels: the general path through quaternions.
    L = np.array(edited.local_matrices())
    T = np.array(edited.local_translations())
    T[:, 0] += shift
    for j, M in local.items():
        L[:, j] = M
    return motion_from_local(edited, L, T)


# -- the fast solver ----------------------------------------------------------------------


class _Solver:
    def __init__(self, edited: Motion, source: Motion, contacts: Contacts, feet: tuple[Foot, ...]):
        self.edited, self.source, self.contacts, self.feet = edited, source, contacts, feet
        self.up = contacts.up_index
        self.horiz = [a for a in range(3) if a != self.up]
        self.fps = edited.fps
        self.e = _Joints(edited)
        self.s = self.e if source is edited else _Joints(source)
        root_columns = edited.skeleton.position_columns[0]
        self.movable = np.array([a in root_columns for a in range(3)])  # root axes

    def solve(self, mode: str = "fast") -> RectifyResult:
        shift, targets, foot_R, anchors = self.plan()
        if mode == "optimize":
            from .rectify_optimize import optimize

            shift, local = optimize(self, shift, targets, foot_R)
        else:
            local = self.ik(shift, targets, foot_R)
        motion = _motion_with(self.edited, shift, local)
        pts = np.array([a[2] for a in anchors]).reshape(-1, 3)
        return RectifyResult(motion, pts, [a[0] for a in anchors], [a[1] for a in anchors])

    def plan(self):
        """Root shift (F, 3), ankle targets and foot orientations per foot, and anchors."""
        foot_R = {f.name: self._foot_orientation(f) for f in self.feet}
        toe_vec = {f.name: self._toe_vectors(f, foot_R[f.name]) for f in self.feet}
        delta = self._root_offset(toe_vec) * self.movable[self.horiz]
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
    def _foot_orientation(self, f: Foot) -> np.ndarray:
        edited = self.e.G(f.ankle)
        planted = self.contacts.mask(f.name)
        want = self.s.G(f.ankle)
        corr = _log(want @ np.swapaxes(edited, -1, -2))
        return _exp(self._ease(corr, planted)) @ edited

    def _ease(self, values: np.ndarray, pinned: np.ndarray) -> np.ndarray:
        """Values kept on pinned frames, eased smoothly to zero away from them."""
        if not pinned.any():
            return np.zeros_like(values)
        w = np.where(pinned, 1e6, 0.0)
        second = _seconds_to_weight(EASE_S, self.fps, 2)
        first = 1e-3 * _seconds_to_weight(EASE_S, self.fps, 1)
        ridge = 1.0
        return banded_smooth(w, values, second, first, ridge).reshape(values.shape)

    def _toe_vectors(self, f: Foot, foot_R: np.ndarray) -> np.ndarray:
        """(F, 3) toe point − ankle under the target foot orientation."""
        if f.toe_joint == f.ankle:
            local = np.broadcast_to(np.asarray(f.toe_offset), (len(foot_R), 3))
        else:
            local = self.e.T(f.toe_joint) + self.e.L(f.toe_joint) @ np.asarray(f.toe_offset)
        return np.einsum("fab,fb->fa", foot_R, local)

    def _planted_offsets(self, f: Foot, toe_vec: np.ndarray):
        """Per frame: planted mask and the ankle-to-anchor offset (pivot about the toe)."""
        heel = self.contacts.mask(f.name, "heel")
        toe_only = self.contacts.mask(f.name, "toe") & ~heel
        offset = np.zeros_like(toe_vec)  # anchor = ankle + offset on planted frames
        stances = self.contacts.intervals(f.name)
        for s, e in stances:
            frames = np.arange(s, e + 1)
            heel_frames = frames[heel[s : e + 1]]
            toe_frames = frames[toe_only[s : e + 1]]
            if len(toe_frames) == 0:
                continue
            if len(heel_frames):
                # The toe stays where it was under the nearest heel-planted frame.
                nearest = heel_frames[np.abs(heel_frames[None] - toe_frames[:, None]).argmin(1)]
                offset[toe_frames] = toe_vec[toe_frames] - toe_vec[nearest]
            else:
                offset[toe_frames] = toe_vec[toe_frames] - toe_vec[toe_frames].mean(axis=0)
        return stances, offset

    # 2. root travel
    def _root_offset(self, toe_vec) -> np.ndarray:
        """Horizontal root offset: planted points move as they did in the original.

        Only the slide the edit *added* goes into the root (an unedited clip keeps its
        path); what the original itself slid is taken out by the IK on the anchors.
        """
        n = self.edited.n_frames
        c = np.zeros(n - 1)
        g = np.zeros((n - 1, 2))
        for f in self.feet:
            stances, offset = self._planted_offsets(f, toe_vec[f.name])
            point = (self.e.P(f.ankle) + offset)[:, self.horiz]
            ref_point = (self.s.P(f.ankle) + offset)[:, self.horiz]
            both = np.zeros(n - 1, dtype=bool)
            for s, e in stances:
                both[s:e] = True
            c += both
            g -= both[:, None] * (np.diff(point, axis=0) - np.diff(ref_point, axis=0))
        if n < 3:
            return np.zeros((n, 2))
        w = np.zeros(n)
        w[0] = 1.0  # pin the start: the clip begins where it did
        second = _seconds_to_weight(ROOT_SMOOTH_S, self.fps, 2) * 1e-2
        delta = banded_smooth(w, np.zeros((n, 2)), second, 0.0, 1e-9, c, g)
        return delta.reshape(n, 2)

    # 3–4. anchors and ankle targets
    def _ankle_targets(self, f: Foot, toe_vec: np.ndarray, delta: np.ndarray):
        n = self.edited.n_frames
        stances, offset = self._planted_offsets(f, toe_vec)
        ankle = np.array(self.e.P(f.ankle))
        ankle[:, self.horiz] += delta
        planted = np.zeros(n, dtype=bool)
        want = ankle.copy()
        anchors = []
        heel_h = self.contacts.heights[(f.name, "heel")]
        toe_h = self.contacts.heights[(f.name, "toe")]
        for s, e in stances:
            sl = slice(s, e + 1)
            anchor = (ankle[sl] + offset[sl]).mean(axis=0)
            anchor[self.up] = self.contacts.ground_height(anchor)
            planted[sl] = True
            want[sl] = anchor - offset[sl]
            want[sl, self.up] = anchor[self.up] + heel_h
            # A pivoting foot: the toe on the ground, the ankle above it.
            pivot = np.any(offset[sl] != 0, axis=-1)
            if pivot.any():
                want[sl][pivot, self.up] = anchor[self.up] + toe_h - toe_vec[sl][pivot, self.up]
            anchors.append((f.name, (s, e), anchor))
        eased = ankle + self._ease(want - ankle, planted)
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
        n = self.edited.n_frames
        need = np.zeros(n)
        for f in self.feet:
            hip = np.array(self.e.P(f.hip))
            hip[:, self.horiz] += delta
            # As far as the original stretched that leg, at least REACH_MARGIN of its length.
            own = np.linalg.norm(
                self.s.P(f.ankle) - self.s.P(f.hip),
                axis=-1,
            )
            full = self._reach(f)
            reach = np.minimum(np.maximum(REACH_MARGIN * full, own), 0.999 * full)
            d = targets[f.name] - hip
            horiz2 = np.sum(d[:, self.horiz] ** 2, axis=-1)
            height = hip[:, self.up] - targets[f.name][:, self.up]
            allowed = np.sqrt(np.maximum(reach**2 - horiz2, 0.0))
            need = np.maximum(need, height - allowed)
        need = np.maximum(need, 0.0)
        return self._upper_envelope(need) if need.any() else need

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
        second = _seconds_to_weight(DROP_SMOOTH_S / 3, self.fps, 2)
        w = np.full(len(need), 1e-3)
        tol = 1e-4 * max(float(need.max()), 1e-9)
        for _ in range(ENVELOPE_PASSES):
            drop = banded_smooth(w, need, second).ravel()
            under = drop < need - tol
            if not under.any():
                break
            w[under] += 1e2 * second**0.5
        return np.maximum(drop, need)

    def _reach(self, f: Foot) -> np.ndarray:
        thigh = np.linalg.norm(self.e.T(f.knee), axis=-1)
        shin = np.linalg.norm(self.e.T(f.ankle), axis=-1)
        return thigh + shin

    # 6. IK
    def ik(self, shift, targets, foot_R) -> dict[int, np.ndarray]:
        """New local rotations of each leg's hip, knee and ankle (joint → (F, 3, 3))."""
        e, parents = self.e, self.edited.skeleton.parents
        out = {}
        for f in self.feet:
            hip, knee, ankle = (e.P(j) + shift for j in f.chain)
            knee_G = e.G(f.knee)
            axis_local = knee_hinge(hip, knee, ankle, knee_G)
            axis = knee_G @ axis_local
            swing, bend, _ = two_bone_ik(hip, knee, ankle, targets[f.name], axis)
            parent_G = e.G(parents[f.hip])
            out[f.hip] = np.swapaxes(parent_G, -1, -2) @ swing @ e.G(f.hip)
            bend_R = axis_angle_matrices(axis_local, bend)
            out[f.knee] = e.L(f.knee) @ bend_R
            new_knee_G = swing @ knee_G @ bend_R
            out[f.ankle] = np.swapaxes(new_knee_G, -1, -2) @ foot_R[f.name]
        return out
