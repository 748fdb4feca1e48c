"""The foot roll (rectify step 4b): a planted foot rolls heel → toe about its toe point
where the leg would otherwise need the hips lower than the reference's own shortfall (a
longer step reaches by lifting the heel, not by crouching); the roll smoothed like the
root drop, on windows around the rolling frames; the toes kept flat on the ground.

The roll reads the solver it serves (its plan, legs and targets: rectify._Solver) but
imports nothing of rectify: rectify builds on it."""

from __future__ import annotations

import functools
import weakref
from dataclasses import dataclass

import numpy as np

from ..motion.kinematics import matmul_fl, matvec_fl
from ..motion.roles import Foot
from ..motion.rotations import axis_angle_fl, rotate_about
from .banded import Banded, Held, seconds_to_weight
from .contacts import GRID_HZ
from .rows import (
    EASE_S,
    ENVELOPE_PASSES,
    _at_times,
    _cos_sin,
    _cross_up,
    _crossing,
    _rows,
    _unit_rows,
)

ROLL_MAX_DEG = 40.0  # how far a planted foot may roll onto its toe to reach
ROLL_STEPS = 41  # roll angles tried (1 degree apart)
ROLL_BLOCK = 8192  # frames of the rolled foot orientations made at a time
_ROLL_ANGLES = np.radians(np.linspace(0.0, ROLL_MAX_DEG, ROLL_STEPS))  # (A,) the grid
_ROLL_ANGLES.setflags(write=False)
ROLL_PAD_S = 4 * EASE_S  # the foot roll's solve: window first tried around rolling frames
ROLL_EDGE = 1e-18  # of the roll's peak: a window whose edges are below this stands for the clip
ROLL_HEEL_W = 1e6  # a planted heel stays down (vs 1 in the air); 10-1000 let it rise a few
# frames early: 3-7 % less jitter, but the contacts count it as slide (0.085 cm on 131_01)


def _roll_system(w: np.ndarray, fps: float) -> Banded:
    """The foot roll's smoothing system (_RollSmoothing.smooth_above) for data weights
    ``w`` (F,)."""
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
    overlapping ones merged (the stops rise with the frames: a range ends where the next
    frame's start passes its stop)."""
    if len(frames) == 0:
        return []
    starts = np.maximum(frames - pad, 0)
    stops = np.minimum(frames + pad + 1, n)
    ends = np.flatnonzero(starts[1:] > stops[:-1])  # the last frame of each range but one
    first = np.concatenate(([0], ends + 1))
    last = np.concatenate((ends, [len(frames) - 1]))
    return list(zip(starts[first].tolist(), stops[last].tolist(), strict=True))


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


class _RollSystems:
    """One foot's roll smoothing systems (_RollSmoothing._smooth_window) by window and
    re-pinning: a window's first pass solves the plan's weights on its frames, each later pass those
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


@dataclass(frozen=True)
class _Rolled:
    """One foot rolled (_FootRoll.roll)."""

    target: np.ndarray  # (F, 3) ankle target
    unrolled_R: np.ndarray  # (3, 3, F) the foot orientation it rolls (not copied)
    toe_vec: np.ndarray  # (F, 3)
    span: tuple[int, int]  # the frames it turns within (a roll of +0 is R = I: outside)
    R: np.ndarray  # (3, 3, n) the roll's rotation on those frames
    roll: np.ndarray  # (F,) radians
    wanted: np.ndarray  # (F,) the least roll that reaches, before its smoothing
    reach: _RollReach  # what it read of its unrolled targets: the second pass reads it again

    @functools.cached_property
    def foot_R(self) -> np.ndarray:
        """(3, 3, F) the rolled foot orientation, made when first read: a plan's first pass
        reads none of its own (the drop reads the targets and toe vectors; the second pass
        rolls the unrolled orientations again, or reads this only where it rolls the
        same), and a long clip's was 0.094x its channels a foot through the drop."""
        foot_R, (start, stop) = self.unrolled_R, self.span
        rolled_R = np.array(foot_R)
        # in blocks of frames: each frame's product alone, the same bits, without a second
        # (3, 3, n) array alive beside the rolled copy
        for b in range(0, stop - start, ROLL_BLOCK):
            r = slice(b, min(b + ROLL_BLOCK, stop - start))  # R's frames
            frames = slice(start + r.start, start + r.stop)
            rolled_R[:, :, frames] = matmul_fl(self.R[:, :, r], foot_R[:, :, frames])
        return rolled_R


class _RollReach:
    """What a foot's roll (_FootRoll.roll) reads of its unrolled targets, whatever the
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

    def axes(self, plan, up: int) -> np.ndarray:
        """(F, 3) the roll's axes: a foot in the air rolls about the axis of its nearest
        planted frame (pointing down after toe-off, its own would be ill-defined and flip)."""
        if self._k is None:
            back = -self.toe_vec  # toe point → ankle
            self._k = _unit_rows(_cross_up(_rows(back, plan.nearest_planted), up))
        return self._k

    def grid_need(self, roller: _FootRoll, f: Foot, rolls: np.ndarray, delta) -> np.ndarray:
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
        solver = roller.solver
        k = _rows(self.axes(solver.prep.foot[f.name], solver.up), frames)
        rolled = pivot + rotate_about(back, k, _ROLL_ANGLES[:, None])
        need = solver._leg_need(f, rolled, delta, frames)
        self._grid = (rolls, need)
        return need

    def edge(self, roller: _FootRoll, f: Foot, delta) -> tuple[np.ndarray, np.ndarray]:
        """_FootRoll._edge_roll's frames and need, made once."""
        if self._edge is None:
            self._edge = roller._edge_roll(f, self, delta)
        return self._edge


class _FootRoll:
    """One solve's foot roll: the rolls it made (per rolled foot: the frames it turns
    within, the roll there (3, 3, n), its orientation) and its smoothing's window solves."""

    def __init__(self, solver):
        # rectify._Solver: its plan, legs and targets; weakly (no cycle keeping a solve's
        # arrays and contacts alive until the collector runs)
        self.solver = weakref.proxy(solver)
        self.rolls: dict[Foot, tuple[tuple[int, int], np.ndarray, np.ndarray]] = {}
        self.smoothing = _RollSmoothing(solver.fps)

    def feet(self, targets, toe_vec, foot_R, delta, allowance, before=None, orient=True):
        """(in place) Each foot's targets, toe vectors (F, 3) and orientations rolled
        (roll), kept in self.rolls; returns each rolled foot's _Rolled. ``before``: per
        foot, an earlier roll of the same targets, the most it may roll on each frame.
        ``orient`` False: the orientations left unrolled and self.rolls empty (a plan's
        first pass, which a second replaces: its rolled orientations, _Rolled.foot_R, are
        made only if the second reads them)."""
        self.rolls = {}
        out = {}
        for f in self.solver.feet:
            if before is not None and f.name not in before:
                continue  # it did not roll before: it does not now
            # the earlier roll taken out of ``before``: roll holds it alone, and lets its
            # rotations go once it does not reuse them (a long clip's peak: 0.37x the
            # channels held through the second pass)
            rolled = self.roll(
                f,
                targets[f.name],
                toe_vec[f.name],
                foot_R[f.name],
                delta,
                allowance,
                None if before is None else before.pop(f.name),
            )
            if rolled is not None:
                targets[f.name], toe_vec[f.name] = rolled.target, rolled.toe_vec
                if orient:
                    foot_R[f.name] = rolled.foot_R
                    self.rolls[f] = (rolled.span, rolled.R, rolled.foot_R)
                out[f.name] = rolled
        return out

    def roll(self, f: Foot, target, toe_vec, foot_R, delta, allowance, before=None):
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
        s = self.solver
        plan = s.prep.foot[f.name]
        reach = self.reach(f, target, toe_vec, delta) if before is None else before.reach
        # the heel stays down while it is planted; the foot rolls where the original's is up
        # (the leg's need read on those frames alone)
        toe = reach.toe
        excess = reach.toe_need - allowance[toe]
        rolls = excess > 0
        frames = toe[rolls]
        if len(frames) == 0 or not self._short_anywhere(f, reach, delta, allowance, excess):
            return None
        k = reach.axes(plan, s.up)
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
        last_roll = None if before is None else before.roll
        before = None  # its rotations, foot and targets: not read again (see feet)
        roll = np.minimum(self.smoothing.smooth_above(wanted, plan), angles[-1])
        if last_roll is not None:
            roll = np.minimum(roll, last_roll)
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
        target = s._above_ground(f, ankle, turned)
        return _Rolled(target, foot_R, turned, span, R, roll, wanted, reach)

    def reach(self, f: Foot, target, toe_vec, delta) -> _RollReach:
        """What roll reads of a foot's targets whatever the allowance, made in a plan's first
        pass (the second rolls the same unrolled targets: it reads the first's _Rolled.reach)."""
        s = self.solver
        plan = s.prep.foot[f.name]
        toe = np.flatnonzero(plan.toe_only)
        return _RollReach(target, toe_vec, toe, s._leg_need(f, _rows(target, toe), delta, toe))

    def _edge_roll(self, f: Foot, reach: _RollReach, delta):
        """The toe-only stance ends (n,) whose true edges lie between frames, and the leg's
        need (A, n) at those edges for each roll angle (_edge_need's hip, reach and target
        there: the toe where it is planted, the foot turned on toward the next frame's):
        the least roll that reaches is taken onto those frames, as the drop takes the need
        there, so the roll a toe-off asks for does not depend on the frame rate (at 24 fps
        the last planted frame falls up to a frame before it and asked for less)."""
        s = self.solver
        plan = s.prep.foot[f.name]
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
        k = _rows(reach.axes(plan, s.up), frames)  # the roll's axes there, made once
        rolled = pivot + rotate_about(-v, k, _ROLL_ANGLES[:, None])  # (A, n, 3)
        hip = _at_times(s._hip_at(f, delta), t)
        return frames, s._stretch_need(rolled - hip, _at_times(s._leg_reach(f), t))

    def _short_anywhere(self, f: Foot, reach: _RollReach, delta, allowance, toe_excess) -> bool:
        """Whether the leg falls short of its targets by more than rounding on any frame
        (the roll's condition), the toe-only frames' ``toe_excess`` read first."""
        s = self.solver
        limit = 1e-9 * s.prep.leg_size
        if (toe_excess > limit).any():
            return True
        if reach.whole_need is None:
            reach.whole_need = s._leg_need(f, reach.target, delta)
        return bool((reach.whole_need - allowance > limit).any())

    def flat_toes(self) -> dict[int, np.ndarray]:
        """Local rotations (3, 3, F) of the toe joints of rolled feet: the toes keep the
        world orientation they had before the roll (flat on the ground, the foot bending at
        the ball). Outside the span a foot turns within (R = I) that is the edit's own
        toe rotation (rolledᵀ·rolled·local there is local to ~1e-16): only the span's
        frames are turned (cmu_01_01: 22 % of the feet's frames)."""
        out = {}
        for f, (span, R, rolled) in self.rolls.items():
            if f.toe_joint == f.ankle:
                continue
            at = slice(*span)
            toe = np.array(self.solver.local_R[f.toe_joint])
            foot = rolled[:, :, at]
            flat = matmul_fl(matmul_fl(R, foot, transpose_a=True), toe[:, :, at])
            toe[:, :, at] = matmul_fl(foot, flat, transpose_a=True)
            out[f.toe_joint] = toe
        return out


class _RollSmoothing:
    """The roll's smoothing at ``fps``: the window solves of one plan, by (plan, window,
    tol): (values, result), kept for the plan's second roll pass."""

    def __init__(self, fps: float):
        self.fps = fps
        self._windows: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    def smooth_above(self, values: np.ndarray, plan) -> np.ndarray:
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

    def _window_solved(self, values, plan, start: int, stop: int, tol: float):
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

    def _smooth_window(self, values, plan, start: int, stop: int, tol: float):
        """smooth_above's re-pinned solve on the frames start:stop alone (free ends there)."""
        second = seconds_to_weight(EASE_S, self.fps, 1) ** 2 / 16
        whole = start == 0 and stop == len(values)
        systems = plan.roll_systems
        key: tuple = (start, stop)
        assert plan.roll_ease is not None, "the plan's roll smoothing was let go"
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
            np.add(w, pin, out=w, where=under)  # w[under] += pin, without the gather
            key = (*key, np.packbits(under).tobytes())  # the frames pinned, pass by pass
        return out
