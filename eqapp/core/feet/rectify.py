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

import weakref
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..motion.kinematics import dot_fl, matmul_fl, matvec_fl
from ..motion.motion import Motion
from ..motion.roles import Foot, find_feet
from ..motion.rotations import axis_angle_fl, exp_fl, log_fl, rotate_about
from ..motion.units import guess_units
from ..threads import single_threaded
from .banded import Banded, seconds_to_weight
from .contacts import Contacts, detect_contacts
from .ik import REACH_MARGIN, _two_bone_ik_fl
from .optimize import Joints, optimize
from .posture import (
    flexion_of_fl,
    limit_flexions,
    limited_hinges,
    reach_offsets,
)
from .reference import _forget, _prepared
from .repaired import _motion_with
from .roll import _FootRoll, _Rolled
from .rows import (
    DROP_SMOOTH_S,
    EASE_S,
    ENVELOPE_PASSES,
    ROOT_SMOOTH_S,
    _any_rows,
    _at_times,
    _brackets,
    _crossing,
    _gaussian_weights,
    _passing,
    _row_norms,
    _rows,
    _set_rows,
    _stacked,
    _stacked_moved,
    _unit_rows,
)

SAME_LEGS = 0.01  # of the leg's length: legs this far from the reference's count as edited
LANDING_REACH = 0.25  # legs: how far along its swing a landing foot may come down
LANDING_STEPS = 33  # knee openings tried between the edit's flexion and the reference's
_LANDING_GRID = np.linspace(0.0, 1.0, LANDING_STEPS)[:, None]  # (G, 1) the openings tried
_LANDING_GRID.setflags(write=False)


#: Above this many bytes of a clip's world rotations (9 · 8 · J · F) its result keeps what
#: rebuilds the turned joints' new world rotations (the legs', the arms' under limited
#: elbows) instead of them (1.3x the channels per result); below it the arrays, faster to
#: read again (the window draws every result).
COMPACT_RESULT_BYTES = 128 * 2**20


#: Frames per block of the IK's per-frame work on a long clip (the legs' solve and the 3x3
#: products after it, into arrays made once): the temporaries are a block's, not the whole
#: clip's (at 100,000 frames they were 1.9x the channels, the solve's peak). A clip this long
#: or shorter is one block, solved as before. The same arithmetic per frame: the same values.
IK_BLOCK = 8192


def _frame_blocks(n: int) -> list[slice]:
    """Slices of at most IK_BLOCK frames covering ``n`` frames (one for a short clip)."""
    return [slice(s, min(s + IK_BLOCK, n)) for s in range(0, n, IK_BLOCK)] or [slice(0, n)]


def _paired_blocks(n: int) -> list[slice]:
    """_frame_blocks, a last block of one frame joined to the one before: numpy's paths for
    one frame alone can differ in the last bit from the same frame among others."""
    blocks = _frame_blocks(n)
    if len(blocks) > 1 and blocks[-1].stop - blocks[-1].start < 2:
        blocks[-2:] = [slice(blocks[-2].start, n)]
    return blocks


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
    own_plan = contacts is None  # no later call can find a plan of contacts made here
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
        return _Solver(edited, source, contacts, feet, limits, own_plan).solve(mode)


# -- the fast solver ----------------------------------------------------------------------


def _compact(edited: Motion) -> bool:
    """Whether a result of ``edited`` keeps what rebuilds its turned joints' world rotations
    rather than the arrays (:data:`COMPACT_RESULT_BYTES`)."""
    return 72 * edited.skeleton.n_joints * edited.n_frames > COMPACT_RESULT_BYTES


class _Given:
    """Called, the array it was given (the dense path's knees, kept as they were made)."""

    def __init__(self, value: np.ndarray):
        self.value = value

    def __call__(self) -> np.ndarray:
        return self.value

    def stacked(self, at: slice = slice(None)) -> np.ndarray:
        """The frames ``at`` of it (as _KneesWorld.stacked gives)."""
        return self.value[..., at]


class _KneesWorld:
    """The knees' new global rotations (3, 3, L, F) under the new hips ``hip_G``, made again
    on every call from what the solve keeps anyway (the same arithmetic: the same values):
    FK's one step where the knee hangs from the hip, else through the joints between hip and
    knee (twists) as the edit has them."""

    def __init__(self, parents, hips, knees, world_R, hip_G, knee_local):
        self.parents, self.hips, self.knees = parents, list(hips), list(knees)
        self.world_R, self.hip_G, self.knee_local = world_R, hip_G, knee_local
        self._shared: weakref.ref | None = None  # the stack a reader still holds a knee of

    def stacked(self, at: slice = slice(None)) -> np.ndarray:
        """(3, 3, L, n) the knees' on frames ``at``."""
        knee_parents = [self.parents[j] for j in self.knees]
        above = _carried_down(self.world_R, self.hips, knee_parents, self.hip_G[..., at], at)
        return matmul_fl(above, self.knee_local[..., at])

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


def _carried_down(world_R, tops: list, lows: list, tops_G: np.ndarray, at=slice(None)):
    """(3, 3, L, n) the new global rotations of ``lows`` when ``tops`` turn to ``tops_G``
    (3, 3, L, n), on frames ``at``: ``tops_G`` where each low is its top, else through the
    joints between them (twists) as the edit has them (``world_R``, its global rotations,
    indexable by joint)."""
    if lows == tops:
        return tops_G
    top_R, low_R = ([world_R[j] for j in js] for js in (tops, lows))
    return matmul_fl(tops_G, matmul_fl(_at_frames(top_R, at), _at_frames(low_R, at), True))


class _Solver:
    def __init__(
        self,
        edited: Motion,
        source: Motion,
        contacts: Contacts,
        feet: tuple[Foot, ...],
        limits: bool = True,
        own_plan: bool = False,
    ):
        """``own_plan``: the reference's plan (reference._Prepared) serves this call alone
        (its contacts were detected for it): let go once the plan is made."""
        self.edited, self.source, self.contacts, self.feet = edited, source, contacts, feet
        self.limits = limits
        self.own_plan = own_plan
        self.roll = True
        self.land_along_swing = True
        self._reaches: dict[str, np.ndarray] = {}
        self._bones: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self._lengths: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # _length_at's terms
        self._moved_joints: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._same: np.ndarray | None = None  # _same_legs, once made
        self._offsets: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # _planted_offsets'
        self._toe_local: dict[str, np.ndarray] = {}  # _toe_vec_fl's toe point in the ankle
        self.up = contacts.up_index
        self.horiz = [a for a in range(3) if a != self.up]
        self.fps = edited.fps
        # a plan for this call alone reads the reference's ankles when asked for
        self.prep = _prepared(source, contacts, feet, self.fps, hold_ankles=not own_plan)
        #: what the IK and the optimizer read of the reference's plan: each knee's limits
        self.knees = {f.name: self.prep.foot[f.name].knee for f in feet}
        self.planted_of = {f.name: self.prep.foot[f.name].planted for f in feet}  # (F,) bool
        self._elbows: tuple | None = None  # the plan's elbows(), once the plan is let go
        self.roller = _FootRoll(self)  # step 4b, and the toes it leaves flat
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
        self._let_go_of_plan()
        known: dict[int, np.ndarray] | None = None
        later = None
        rebuilt: dict | None = {} if _compact(self.edited) else None
        if mode == "optimize":
            first = {k: np.moveaxis(v, -1, 0) for k, v in foot_R.items()}
            shift, local = optimize(self, shift, targets, first)
            local = {j: np.moveaxis(M, 0, -1) for j, M in local.items()}
            del first
            self._let_go_of_reference_plan()
        else:
            self._let_go_of_reference_plan()  # the IK reads only the knees' limits of it
            known = {}
            # the hips' and ankles' local rotations only feed the channels: made if asked for
            local, later = self._ik_parts(shift, targets, foot_R, known, rebuilt)
        local.update(self.roller.flat_toes())
        # the plan's foot orientations and rolls are in the joints' rotations now: let go
        # before the elbows and the result are made (a long clip's peak: 0.3x the channels)
        del targets, foot_R
        self.roller.rolls = {}
        if self.limits:  # the elbows too: an arm edit must not hyperextend them either
            arms, limits = self._elbows if self._elbows is not None else self.prep.elbows()
            elbows = limited_hinges(self.edited, self.source, arms, limits=limits)
            local.update({j: np.moveaxis(M, 0, -1) for j, M in elbows.items()})
        motion = _motion_with(self.edited, shift, local, known, later, rebuilt)
        pts = np.array([a[2] for a in anchors]).reshape(-1, 3)
        return RectifyResult(motion, pts, [a[0] for a in anchors], [a[1] for a in anchors])

    def _let_go_of_plan(self) -> None:
        """Drop what the plan kept for its own steps (moved joints, planted offsets and the
        toe vectors they were made for, leg reaches, bone lengths, the legs' likeness):
        made again if asked for, the same values; held through the IK and the elbows they
        were 0.4x the channels of a long clip, at its peak."""
        self._moved_joints.clear()
        self._offsets.clear()
        self._reaches.clear()
        self._bones.clear()
        self._lengths.clear()
        self._same = None

    def _let_go_of_reference_plan(self) -> None:
        """A reference plan made for this call alone (:attr:`own_plan`) let go once the
        plan is made, its elbows' limits found first: what comes after reads only the
        knees' (:attr:`knees`) and the elbows' limits of it. A batch's (contacts detected
        per call) was held to the result: 0.9x the channels of a long clip through the IK
        and the elbows, at the save path's peak. A plan of the caller's contacts stays
        (the window rectifies every move against it)."""
        if not self.own_plan or not hasattr(self, "prep"):
            return
        if self.limits:
            self._elbows = self.prep.elbows()
        _forget(self.prep)
        del self.prep  # a read of it after this fails loudly

    def plan(self):
        """Root shift (F, 3), ankle targets (F, 3) and foot orientations (3, 3, F) per foot,
        and anchors."""
        foot_R = self._foot_orientations()
        toe_vec = {f.name: self._toe_vec_fl(f, foot_R[f.name]).T for f in self.feet}
        delta = self._root_offset() * self.movable[self.horiz]
        self._spent("root")
        moves: dict[str, np.ndarray] = {}
        if self.land_along_swing:
            landed, carry = self._landings(toe_vec, delta)
            if landed:
                carry *= self.movable[self.horiz]
                delta = delta + carry
                moves = self._anchor_moves(landed, carry)
            del landed, carry
        targets, anchors = {}, []
        for f in self.feet:
            target, foot_anchors = self._ankle_targets(f, toe_vec[f.name], delta, moves.get(f.name))
            targets[f.name] = target
            anchors += foot_anchors
        self._offsets.clear()  # the landings' and the targets' alone (0.03x a long clip's a foot)
        if self.own_plan:  # the eases' last reader (the reference's own targets), then go
            self._own_need()
            self._spent("ease")
        self.roller.rolls = {}
        unrolled = dict(targets), dict(foot_R), dict(toe_vec)
        first: dict[str, _Rolled] = {}
        if self.roll:
            allowance = self._same_legs() * self._own_need()
            # the orientations are the second pass's to roll (a first pass's, if it rolls
            # the same): none made here (0.094x a long clip's channels a foot, at the drop)
            first = self.roller.feet(targets, toe_vec, foot_R, delta, allowance, orient=False)
        drop = self._root_drop(targets, delta, toe_vec) * self.movable[self.up]
        self._spent("envelope")
        if first:
            # The drop serves the reach no roll gives (a roll at its limit): with the hips
            # that low, the feet roll only for what is left, never more than without it
            # (rolled for the whole reach and then lowered, a planted leg came out shorter
            # than its target's distance: the hop's knee bent 34 degrees against the edit's
            # 7 before a toe-first landing, the jog's 32 against the original's 0 at toe-off)
            targets, foot_R, toe_vec = (dict(d) for d in unrolled)
            # the second pass's copies hold what it reads: a foot it rolls lets its unrolled
            # orientations go (held to the IK's end, they were 0.09x the channels a foot)
            del unrolled
            lowered = allowance + np.maximum(drop, 0.0)
            self.roller.feet(targets, toe_vec, foot_R, delta, lowered, first)
        del first  # both passes made: let their leg needs go (a long clip's)
        self._spent("roll_ease")
        # frames last ((3, F) transposed), as the joints' pieces it moves: no mixed layouts
        shift = np.empty((self.edited.n_frames, 3), order="F")
        for k, a in enumerate(self.horiz):
            shift[:, a] = delta[:, k]
        shift[:, self.up] = -drop
        # the reach reads none of the moved joints, planted offsets and toe vectors the
        # steps above made (0.3x a long clip's channels, at the plan's peak)
        del toe_vec, moves, delta, drop
        self._moved_joints.clear()
        self._offsets.clear()
        if self.limits:
            shift += self._within_reach(targets, shift)
        return shift, targets, foot_R, anchors

    def _spent(self, *systems: str) -> None:
        """A plan for this call alone (:attr:`own_plan`) lets ``systems`` go after their
        last use (reference._Prepared.let_go: 0.06x a long clip's channels each, all six
        held through the plan's peak); a plan kept for later calls keeps them."""
        if self.own_plan:
            self.prep.let_go(*systems)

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

    # 1. foot orientation
    def _foot_orientations(self) -> dict[str, np.ndarray]:
        """Per foot (3, 3, F): the original's on contact frames, eased into the edited."""
        out = {}
        for f in self.feet:  # one foot at a time, each its own array: the same values
            edited = self.world_R[f.ankle]  # (3, 3, F)
            want = self.prep.ankle_R(f)
            n = edited.shape[-1]
            # the 3x3 products, logs and exps a block of frames at a time, into arrays made
            # once: each frame's arithmetic alone, the same bits; made whole, their
            # temporaries were 0.75x a long clip's channels (the plan's first peak)
            blocks = _paired_blocks(n)
            corr = np.empty((3, n))  # (3, F): log_fl's layout
            for b in blocks:
                corr[:, b] = log_fl(matmul_fl(want[..., b], np.swapaxes(edited[..., b], 0, 1)))
            eased = self._ease(corr.T, f.name).T  # the whole clip: one banded solve
            del corr, want
            R = out[f.name] = np.empty((3, 3, n))  # matmul_fl's layout
            for b in blocks:
                R[..., b] = matmul_fl(exp_fl(eased[:, b]), edited[..., b])
        return out

    def _ease(self, values: np.ndarray, foot: str) -> np.ndarray:
        """Values (F, k) kept on the foot's planted frames, eased smoothly to zero away."""
        assert "ease" not in self.prep.spent, "the plan's ease was let go"
        ease = self.prep.foot[foot].ease
        if ease is None:
            return np.zeros_like(values)
        return ease.solve(values)

    def _toe_vec_fl(self, f: Foot, foot_R: np.ndarray, at: slice = slice(None)) -> np.ndarray:
        """(3, n) toe point − ankle under the target foot orientation (3, 3, n) of the
        frames ``at``."""
        offset = np.asarray(f.toe_offset, dtype=float)
        if f.toe_joint == f.ankle:
            return matvec_fl(foot_R, np.broadcast_to(offset[:, None], (3, foot_R.shape[-1])))
        local = self._toe_local.get(f.name)  # the edit's own toe joint: the same every time
        if local is None:
            toe = f.toe_joint
            local = self.local_t[toe] + matvec_fl(self.local_R[toe], offset[:, None])
            self._toe_local[f.name] = local
        return matvec_fl(foot_R, local[:, at])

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
        root = prep.system("root")
        if root is None:
            return np.zeros((n, 2))
        g = prep.root_g_ref.copy(order="K")
        for f in self.feet:
            both = prep.foot[f.name].both
            assert both is not None  # the root solve exists only for clips of 3+ frames
            g -= both[:, None] * np.diff(self.world_p[f.ankle][self.horiz], axis=1).T
        g *= prep.travelling[:, None]
        return self._stopped(root.solve(np.zeros((n, 2)), prep.root_c[:, None] * g))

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
        # np.clip's values (einsum's sums are never -0) without its dispatch
        ahead = np.einsum("na,na->n", moved, travel)
        ahead = np.minimum(np.maximum(ahead, 0.0), LANDING_REACH * legs)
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
                toe_vec[f.name] = solver._toe_vec_fl(f, prep.ankle_R(f)).T
                targets[f.name] = solver._ankle_targets(f, toe_vec[f.name], delta)[0]
                # what the foot's targets were made from, cached for the foot alone: let go
                # before the next foot's (its moved ankle, planted offsets and toe point,
                # 0.1x a long clip's channels a foot, held through the need's peak)
                solver._moved_joints.clear()
                solver._offsets.clear()
                solver._toe_local.clear()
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

    def _upper_envelope(self, need: np.ndarray) -> np.ndarray:
        """A smooth curve at or above ``need``: a banded solve, re-pinned where it dips under.

        A plain moving maximum has corners that show as a bob in the hips; this touches the
        peaks and passes over the valleys with a continuous second derivative.
        """
        from scipy.ndimage import correlate1d, maximum_filter1d

        # Widen the peaks first, so the pinned solve has room to pass over the slopes
        # (gaussian_filter1d's values, its kernel made once: _gaussian_weights).
        width = max(3, round(DROP_SMOOTH_S * self.fps) | 1)
        need = np.maximum(
            correlate1d(
                maximum_filter1d(need, width, mode="nearest"),
                _gaussian_weights(width / 4),
                mode="nearest",
            ),
            need,
        )
        second = self.prep.envelope_second
        system = self.prep.system("envelope")
        assert system is not None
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
            np.add(w, pin, out=w, where=under)  # w[under] += pin, without the gather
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
        terms = self._lengths.get(f.name)  # asked for at three flexions a leg: made once
        if terms is None:
            a2, b2 = self._bones2(f)
            terms = self._lengths[f.name] = (a2 + b2, 2 * np.sqrt(a2 * b2))
        both, twice = terms  # the same sum, in the same order
        return np.sqrt(both + twice * np.cos(min(max(flexion, 0.0), np.pi)))

    def _reach(self, f: Foot) -> np.ndarray:
        a2, b2 = self._bones2(f)
        thigh, shin = np.sqrt(a2), np.sqrt(b2)
        return thigh + shin

    # 6. IK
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

    def _floors(self, target: np.ndarray, hip: np.ndarray, foot_R, at=slice(None)):
        """(L, n) the lowest ankle height allowed (heel and toe over the ground at their
        planted heights, the foot at its target orientation), from each hip (3, L, n), on
        the frames ``at`` (``foot_R``: per foot (3, 3, F), every frame)."""
        out = np.empty(target.shape[1:])
        c, up = self.contacts, self.up
        for i, f in enumerate(self.feet):
            ankle = target[:, i].T
            toe_vec = self._toe_vec_fl(f, foot_R[f.name][..., at], at).T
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
        result keeps that, not the arrays; ``later`` then rebuilds them too, and ``known``
        gets no knees). A long clip's per-frame work in blocks of IK_BLOCK frames."""
        parents = self.edited.skeleton.parents
        feet = self.feet
        hips, knees = [f.hip for f in feet], [f.knee for f in feet]
        n, blocks = self.edited.n_frames, _frame_blocks(self.edited.n_frames)
        legs = _LegFrames(self, shift, targets)
        limit_at, floors = self._ik_limits(legs, foot_R, blocks)
        world_R = self.world_R  # the closures below hold arrays and pieces, not the solver
        hips_G, bends, cos_bends, sin_bends = (_Gathered(n) for _ in range(4))
        # a long edit's world and local rotations may be made anew on every read: each
        # joint's read once, and one kind at a time (the hips', then the knees')
        hip_R = legs.read(world_R, hips)
        for at in blocks:
            hip, knee, ankle, target, axis = legs.at(at)
            floor = None if floors is None else (self.up, floors[:, at])
            swing, bend, _, cos_bend, sin_bend = _two_bone_ik_fl(
                hip, knee, ankle, target, axis, reached=False, limit=limit_at(at), floor=floor
            )
            del hip, knee, ankle, target, axis
            bends.put(at, bend)
            cos_bends.put(at, cos_bend)
            sin_bends.put(at, sin_bend)
            hips_G.put(at, matmul_fl(swing, _at_frames(hip_R, at)))
            del swing, bend, cos_bend, sin_bend
        del legs, hip_R, floors, limit_at
        knees_local = _Gathered(n)
        knee_L = _LegFrames.read(self.local_R, knees)
        axis_local = np.stack([self.knees[f.name].hinge for f in feet], axis=1)[:, :, None]
        for at in blocks:
            turn = (cos_bends.whole[:, at], sin_bends.whole[:, at])
            bend_R = axis_angle_fl(axis_local, bends.whole[:, at], turn)
            knees_local.put(at, matmul_fl(_at_frames(knee_L, at), bend_R))
            del bend_R
        del knee_L, bends, cos_bends, sin_bends
        hip_G, knee_local = hips_G.whole, knees_local.whole
        knees_world = _KneesWorld(parents, hips, knees, world_R, hip_G, knee_local)
        out = {f.knee: knee_local[:, :, i] for i, f in enumerate(feet)}
        knees_G: _Given | _KneesWorld
        new_knee_G = None
        if rebuilt is not None:  # a long result: the knees' rebuilt when read (0.19x a pair)
            knees_G = knees_world
            rebuilt.update({f.knee: knees_world.joint(i) for i, f in enumerate(feet)})
        else:
            gathered = _Gathered(n)
            for at in blocks:
                gathered.put(at, knees_world.stacked(at))
            new_knee_G = gathered.whole
            knees_G = _Given(new_knee_G)
        feet_R = [_unpinned(foot_R[f.name]) for f in feet]  # the plan's, not side by side
        if known is not None:
            for i, f in enumerate(feet):
                known[f.hip] = hip_G[:, :, i]
                if new_knee_G is not None:
                    known[f.knee] = new_knee_G[:, :, i]
                known[f.ankle] = feet_R[i]
        del new_knee_G  # the closure holds it through knees_G

        later = _HipsAndAnkles(parents, feet, world_R, hip_G, knees_G, feet_R, n)
        return out, later

    def _ik_limits(self, legs: _LegFrames, foot_R, blocks: list[slice]):
        """For the IK with ``limits`` on: what gives the knee limit of the frames ``at``
        (bend (L, n) → allowed bend), and the floors (L, F) (_floors); (a function giving
        None, None) with limits off. The limit eases over the whole clip: on a clip of more
        than one block the unlimited bends are solved first, block by block (the IK's
        values before its limit), and limited at once."""
        if not self.limits:
            return (lambda at: None), None
        n = self.edited.n_frames
        flexes, floors = _Gathered(n), _Gathered(n)
        unlimited = _Gathered(n) if len(blocks) > 1 else None
        for at in blocks:
            hip, knee, ankle, target, axis = legs.at(at)
            floors.put(at, self._floors(target, hip, foot_R, at))
            flexes.put(at, flexion_of_fl(hip, knee, ankle, axis))  # the edited knees
            if unlimited is not None:
                unlimited.put(at, _two_bone_ik_fl(hip, knee, ankle, target, axis, reached=False)[1])
        flex = flexes.whole
        knee_limits = [self.knees[f.name] for f in self.feet]
        planted = [self.planted_of[f.name] for f in self.feet]

        def limit(bend):
            return bend + self._eased_limit(flex + bend, knee_limits, planted)

        if unlimited is None:
            return (lambda at: limit), floors.whole
        limited = limit(unlimited.whole)
        del unlimited
        return (lambda at: lambda bend: limited[:, at]), floors.whole


class _HipsAndAnkles:
    """The hips' and ankles' new local rotations (joint → (3, 3, F)) from their new global
    rotations (the IK's, the knees' as ``knees_G`` gives them), made when asked for (only
    the channels need them): called, every frame's, in blocks of IK_BLOCK frames;
    :meth:`frames`, what gives them on any frames, for a reader of the channels a block of
    frames at a time (the BVH writer: every frame's were 0.4x the channels at its peak).
    The same arithmetic per frame: the same values. Holds arrays and pieces, not the
    solver."""

    def __init__(self, parents, feet, world_R, hip_G, knees_G, feet_R, n: int):
        self.parents, self.feet, self.world_R = parents, feet, world_R
        self.hip_G, self.knees_G, self.feet_R, self.n = hip_G, knees_G, feet_R, n

    def __call__(self) -> dict[int, np.ndarray]:
        at_frames = self.frames()
        hip_local, ankle_local = _Gathered(self.n), _Gathered(self.n)
        for at in _frame_blocks(self.n):
            hip, ankle = at_frames(at)
            hip_local.put(at, hip)
            ankle_local.put(at, ankle)
        return self._by_joint(hip_local.whole, ankle_local.whole)

    def frames(self):
        """What gives the (3, 3, L, n) hips' and ankles' local rotations on frames ``at``;
        it holds the parents' global rotations, read once here (a long edit may make them
        anew on every read)."""
        parents, world_R, feet = self.parents, self.world_R, self.feet
        knees = [f.knee for f in feet]
        hip_parents = [parents[f.hip] for f in feet]
        ankle_parents = [parents[f.ankle] for f in feet]
        # each joint's read once (both hips hang from one pelvis)
        above_R = {j: world_R[j] for j in {*hip_parents, *knees, *ankle_parents}}
        parent_R = [above_R[j] for j in hip_parents]

        def at_frames(at: slice) -> tuple[np.ndarray, np.ndarray]:
            parent_G = _at_frames(parent_R, at)
            hip = matmul_fl(parent_G, self.hip_G[..., at], transpose_a=True)
            above = _carried_down(above_R, knees, ankle_parents, self.knees_G.stacked(at), at)
            return hip, matmul_fl(above, _at_frames(self.feet_R, at), True)

        return at_frames

    def frames_by_joint(self):
        """What gives joint → (3, 3, n) the hips' and ankles' on frames ``at``."""
        at_frames = self.frames()
        return lambda at: self._by_joint(*at_frames(at))

    def _by_joint(self, hip: np.ndarray, ankle: np.ndarray) -> dict[int, np.ndarray]:
        rest = {}
        for i, f in enumerate(self.feet):
            rest[f.hip] = hip[:, :, i]
            rest[f.ankle] = ankle[:, :, i]
        return rest


class _Gathered:
    """Arrays of blocks of frames (frames last) gathered into one for every frame: written
    into it on a clip of several blocks; a clip of one block keeps its block's as it is
    (a short clip's solve copies nothing)."""

    def __init__(self, n: int):
        self.n = n
        self._whole: np.ndarray | None = None

    def put(self, at: slice, part: np.ndarray) -> None:
        if self._whole is None:
            if part.shape[-1] == self.n:
                self._whole = part
                return
            self._whole = np.empty((*part.shape[:-1], self.n))
        self._whole[..., at] = part

    @property
    def whole(self) -> np.ndarray:
        assert self._whole is not None  # every block was put
        return self._whole


def _unpinned(a: np.ndarray) -> np.ndarray:
    """``a``, or a copy of it where it is a view of a larger array (one foot's of the feet
    side by side, the other foot rolled anew): a result keeps it, not the whole."""
    return a.copy() if a.base is not None and a.base.nbytes > a.nbytes else a


def _at_frames(pieces: list, at: slice) -> np.ndarray:
    """(3, [3,] k, n) the arrays ``pieces`` side by side, on frames ``at``."""
    return _stacked([p[..., at] for p in pieces], range(len(pieces)))


class _LegFrames:
    """The legs' IK inputs, frames last, on any block of frames: the hips, knees and
    ankles (3, L, n) moved by the root shift, the ankle targets (3, L, n) and the knees'
    world hinge axes (3, L, n), the latter made for every frame at once (a long edit's
    world rotations may be made anew on every read: the knees' are read once). The last
    block asked for is kept: a short clip's one block is made once for both IK passes."""

    def __init__(self, solver: _Solver, shift: np.ndarray, targets: dict):
        feet = solver.feet
        self.shift = shift
        self.positions = [
            self.read(solver.world_p, [getattr(f, role) for f in feet])
            for role in ("hip", "knee", "ankle")
        ]
        self.targets = [targets[f.name] for f in feet]
        axis_local = np.stack([solver.knees[f.name].hinge for f in feet], axis=1)  # (3, L)
        knee_R = self.read(solver.world_R, [f.knee for f in feet])
        axis = _Gathered(len(shift))
        for at in _frame_blocks(len(shift)):
            axis.put(at, np.einsum("abkf,bk->akf", _at_frames(knee_R, at), axis_local))
        self.axis = axis.whole
        self._last: tuple[slice, tuple] | None = None

    @staticmethod
    def read(pieces, joints) -> list[np.ndarray]:
        return [pieces[j] for j in joints]

    def at(self, at: slice) -> tuple:
        """hip, knee, ankle, target, axis on the frames ``at``."""
        if self._last is not None and self._last[0] == at:
            return self._last[1]
        shift = self.shift[at]
        hip, knee, ankle = (
            _stacked_moved([p[:, at] for p in ps], range(len(ps)), shift) for ps in self.positions
        )
        target = np.stack([t[at].T for t in self.targets], axis=1)
        self._last = (at, (hip, knee, ankle, target, self.axis[:, :, at]))
        return self._last[1]
