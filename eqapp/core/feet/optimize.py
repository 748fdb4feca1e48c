"""``rectify(mode="optimize")``: a spacetime least-squares polish of the fast result.

Glossary: F frames; the root follows the fast solve's path (its travel, its drop where
reach requires one, its rise where a knee at its limit cannot fold: the fast solve's rules,
in one place), and each leg is its own problem: per frame the unknowns x are the hip's
world rotation from the edited one (rotation vector ω, 3) and the knee's extra bend θ (1)
about its hinge — 4 columns, frame-major. (With the root an unknown too, the legs were one
problem of 3 + 4·legs columns, and the root rose 1.1 cm on an unedited clip to ease one
foot's lift off the floor: the whole body moved to spare one leg.)

Minimised per leg (positions in cm):

    Σ w_c |ankle − target|² on planted frames (where the fast solve put them: its anchors)
  + Σ w_d |x − x₀|²              (stay near the edited motion: hip, knee)
  + Σ w_s |Δ²x|²                 (the change is smooth in time)

x₀ is 0 (the edited legs) where the legs are the reference's and the fast solve's x where
the edit changed them (_Solver._same_legs between): the root now travels over the planted
feet, and the edit's joint angles put a swinging foot where the body no longer is. The fast
solve's swing is the edit's foot path with its corrections eased from anchor to anchor;
pulled back to the edit's angles instead, a leg lost the trailing swing the root travel
gave it after toe-off (cmu_01_01's stride swing 1.34 fast, 1.28 optimized), while an
unedited clip keeps its own legs (0.1-0.3 cm from its input, fast 0.3).

subject to the ankle above its floor (heel and toe over the ground) and the knee not past
the fast solve's straightness and, with joint limits on, within the original's own flexion
range (signed, about the original's hinge: never backwards), all as heavy residuals on the
frames where they bind (an active set, re-checked after every Gauss–Newton step; the knees
are then put exactly inside their limits). The normal equations are banded
(two frames either side), so each step is one ``solveh_banded``: no dense matrix anywhere.
The foot keeps the fast solve's orientation. The floor reruns (see PENALTY_ROUNDS) are
per leg: only a leg that still misses its floor is solved again, from where it stopped.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy.linalg import solveh_banded

from ..motion.motion import Motion
from ..motion.roles import Foot
from ..motion.rotations import axis_angle_matrices, exp_rotvecs, log_matrices
from .banded import seconds_to_weight
from .ik import REACH_MARGIN
from .posture import flexion_of

CONTACT_W = 1e4  # per cm²: planted ankles on their targets
LIMIT_W = 1e4  # floors and knee straightness, where they bind
# The deviation term pulls a swinging foot back toward the edit's, which may be in the
# ground: while a floor is still missed by more than FLOOR_TOL_CM after the steps, the
# limits' weight grows tenfold and the steps run again (at most PENALTY_ROUNDS times).
# Half the 2-mm penetration the repair must stay within: at 0.5 mm a hop's 0.7-mm miss ran
# a third round at 100x, whose knee swung 0.5 -> 14 -> 3 degrees over ten frames (jitter
# 1.42x the edit's; 1.31x at 1 mm, every gait clip's floor within 0.7 mm).
FLOOR_TOL_CM = 0.1
PENALTY_ROUNDS = 3
SMOOTH_S = 0.1  # seconds: time constant of the smoothness term (0.05: 1.5–1.9x jitter)
STEPS = 6  # Levenberg–Marquardt trials; a step is kept only if the cost falls
BOUND_SLACK_CM = 1e-6  # a floor binds where the ankle is this far below it (rounding's 1e-11)
BOUND_SLACK_RAD = 1e-9  # a knee limit binds where the knee is this far past it


class Joints:
    """Single joints' (F, 3, 3) rotations and (F, 3) translations/positions, frames first,
    taken from a clip's frames-last transforms (computed once if missing), not the whole
    body: the optimizer's view of the edited clip."""

    def __init__(self, motion: Motion):
        self._arrays = {
            "local_rotation": motion.local_rotations_fl(),
            "local_translation": motion.local_translations_fl(),
            **dict(zip(("rotation", "position"), motion.world_fl(), strict=True)),
        }
        self._memo: dict[tuple[str, int], np.ndarray] = {}

    def _get(self, kind: str, j: int) -> np.ndarray:
        value = self._memo.get((kind, j))
        if value is None:
            value = np.ascontiguousarray(np.moveaxis(self._arrays[kind][..., j, :], -1, 0))
            self._memo[(kind, j)] = value
        return value

    def local_rotation(self, j: int) -> np.ndarray:
        """(F, 3, 3) joint j's rotation relative to its parent."""
        return self._get("local_rotation", j)

    def local_translation(self, j: int) -> np.ndarray:
        """(F, 3) joint j's offset from its parent (position channels included)."""
        return self._get("local_translation", j)

    def rotation(self, j: int) -> np.ndarray:
        """(F, 3, 3) joint j's world rotation."""
        return self._get("rotation", j)

    def position(self, j: int) -> np.ndarray:
        """(F, 3) joint j's world position."""
        return self._get("position", j)


@dataclass(frozen=True)
class _Leg:
    """One leg's fixed share of the problem: its joints, the edited hip's world rotation,
    the knee hinge (in the knee frame), bone lengths, and per frame what binds it."""

    foot: Foot
    index: int  # the leg's place among the unknowns
    hip_R: np.ndarray  # (F, 3, 3) edited hip, world
    hinge: np.ndarray  # (3,) knee hinge axis, knee frame
    thigh: np.ndarray  # (F,) length
    shin: np.ndarray  # (F,)
    thigh_offset: np.ndarray  # (F, 3) knee − hip in the hip's frame
    between: np.ndarray  # (F, 3, 3) hip → knee's parent (twist joints between them)
    knee_rest: np.ndarray  # (F, 3, 3) between · the edited knee's local rotation
    shin_offset: np.ndarray  # (F, 3) ankle − knee in the knee's frame
    below: np.ndarray | None  # (F, 3, 3) knee → ankle's parent (twists between), or None
    planted: np.ndarray  # (F,) bool
    target: np.ndarray  # (F, 3) ankle targets of the fast solve
    floor: np.ndarray  # (F,) lowest ankle height
    flex_min: np.ndarray | None = None  # (F,) least knee flexion allowed
    flex_max: float = np.inf  # most knee flexion allowed (the joint limit)

    @property
    def columns(self) -> np.ndarray:
        """The unknowns this leg's residuals touch: its four, in its own problem."""
        return np.arange(4)


@dataclass(frozen=True)
class _State:
    """A point of one leg's search: the root offset (F, 3) (the fast solve's, fixed), the
    hip's world rotation change Q (F, 3, 3) and the knee's extra bend θ (F,)."""

    root: np.ndarray
    hip: np.ndarray
    bend: np.ndarray

    def deviation(self) -> np.ndarray:
        """(F, 4) x: the hip's rotation vector and the knee's bend."""
        return np.concatenate([log_matrices(self.hip), self.bend[:, None]], axis=1)

    def stepped(self, dx: np.ndarray) -> _State:
        return _State(self.root, exp_rotvecs(dx[:, :3]) @ self.hip, self.bend + dx[:, 3])


@dataclass(frozen=True)
class _Residual:
    """Weighted residual rows w·|J·dx − r|² on the frames ``on``, over the unknowns ``cols``."""

    on: np.ndarray  # (F,) bool
    cols: np.ndarray
    J: np.ndarray  # (F, m, len(cols)), residuals per cm
    r: np.ndarray  # (F, m)
    w: float


@dataclass(frozen=True)
class _Problem:
    """Everything about one leg that stays fixed while the solver iterates."""

    joints: Joints  # of the edited clip
    leg: _Leg
    up: int
    cm: float  # centimetres per file unit
    w_d: np.ndarray  # (4,) deviation weights
    w_s: float  # smoothness weight
    limit_w: float = LIMIT_W  # floors and knee limits
    slope: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (3,) ground rise per unit
    near: np.ndarray | float = 0.0  # (F, 4) x₀: the x the deviation term pulls toward


@dataclass(frozen=True)
class _Linear:
    """The problem linearised at a state: residual rows, x, the cost, and which limits bind
    (per leg, floor and knee) — kept binding until the next accepted step."""

    rows: tuple[_Residual, ...]
    x: np.ndarray
    cost: float
    active: tuple[np.ndarray, np.ndarray]


def optimize(solver, shift, targets, foot_R):
    """(shift, local rotations joint → (F, 3, 3)) refined from the fast solve's: the root
    stays on the fast solve's path (``shift``), each leg is polished on its own."""
    fast_local = solver.ik(shift, targets, foot_R)
    local = {}
    for problem, state in _setup(solver, shift, targets, foot_R, fast_local):
        state = _solve_leg(problem, state)
        if solver.limits:
            state = _within_limits(problem, state, solver)
        local.update(_local_rotations(problem, state, solver, foot_R))
    return shift, local


def _solve_leg(problem: _Problem, state: _State) -> _State:
    """The leg's Levenberg–Marquardt descent, then while its floor is missed the same
    descent with the limits weighted tenfold, from where the last stopped (a leg that holds
    its floor is not solved again)."""
    n = len(state.root)
    lin = linearise(problem, state, (np.zeros(n, bool), np.zeros(n, bool)))
    state, lin = _descend(problem, state, lin)
    for _round in range(PENALTY_ROUNDS):
        if _floor_miss_cm(problem, state) <= FLOOR_TOL_CM:
            break
        problem = replace(problem, limit_w=10 * problem.limit_w)
        state, lin = _descend(problem, state, linearise(problem, state, lin.active))
    return state


def _descend(problem: _Problem, state: _State, lin: _Linear) -> tuple[_State, _Linear]:
    """STEPS Levenberg–Marquardt trials from ``state``; a step is kept if the cost falls."""
    lam = 1.0
    for _step in range(STEPS):
        trial = state.stepped(_solve(lin, problem, lam))
        t_lin = linearise(problem, trial, lin.active)
        if t_lin.cost < lin.cost:
            state, lin = trial, t_lin
            lam /= 3.0
        else:
            lam *= 10.0
    return state, lin


def _floor_miss_cm(problem: _Problem, state: _State) -> float:
    """The most the leg's ankle is below its floor (cm, 0 when it is not)."""
    leg = problem.leg
    ankle = _leg_now(problem.joints, leg, state)[2]
    floor = leg.floor + (ankle - leg.target) @ problem.slope
    return max(0.0, float(np.max(floor - ankle[:, problem.up])) * problem.cm)


def _within_limits(problem: _Problem, state: _State, solver) -> _State:
    """The state with the knee's bend put inside its joint limit (the heavy residual
    leaves a little slack; the limit holds in every mode)."""
    leg = problem.leg
    flex = _leg_now(problem.joints, leg, state)[-1]
    knee = solver.knees[leg.foot.name]
    return replace(state, bend=state.bend + knee.limit(flex) - flex)


def _setup(solver, shift, targets, foot_R, fast_local) -> list[tuple[_Problem, _State]]:
    """Per leg its problem and the fast solve's state."""
    joints = solver.joints
    parents = solver.edited.skeleton.parents
    cm = solver.contacts.scale_to_cm
    w_s = seconds_to_weight(SMOOTH_S, solver.fps, 2)
    ground = solver.contacts.ground_height
    slope = ground(np.eye(3)) - ground(np.zeros(3))  # a tilted plane: linear in x
    edited = (1.0 - solver._same_legs())[:, None]  # (F, 1) how far the edit moved the legs
    out = []
    for i, f in enumerate(solver.feet):
        hip_R = joints.rotation(f.hip)
        parent_R = joints.rotation(parents[f.hip])
        hip = parent_R @ fast_local[f.hip] @ np.swapaxes(hip_R, -1, -2)  # vs edited
        hinge = solver.knees[f.name].hinge  # the original's, not the edited clip's
        # The fast knee: L_knee · R(axis, θ); recover θ from the fast local rotation.
        rel = np.swapaxes(joints.local_rotation(f.knee), -1, -2) @ fast_local[f.knee]
        bend = np.einsum("fa,a->f", log_matrices(rel), hinge)
        between = np.swapaxes(hip_R, -1, -2) @ joints.rotation(parents[f.knee])
        leg = _Leg(
            foot=f,
            index=i,
            hip_R=hip_R,
            hinge=hinge,
            thigh=np.linalg.norm(joints.position(f.knee) - joints.position(f.hip), axis=-1),
            shin=np.linalg.norm(joints.position(f.ankle) - joints.position(f.knee), axis=-1),
            thigh_offset=np.einsum(
                "fba,fb->fa", hip_R, joints.position(f.knee) - joints.position(f.hip)
            ),
            between=between,
            knee_rest=between @ joints.local_rotation(f.knee),
            **_shin(joints, parents, f),
            planted=solver.contacts.mask(f.name),
            target=targets[f.name],
            floor=_floor(solver, f, targets[f.name], foot_R[f.name]),
        )
        state = _State(shift, hip, bend)
        leg = _with_limits(solver, joints, leg, state)
        # The planted ankle stays where the fast solve put it: on the anchor where it
        # reaches, short of it where the reference's own leg fell short (an unedited clip
        # keeps its legs; chasing the anchor there would pull the knee straight).
        leg = replace(leg, target=_leg_now(joints, leg, state)[2])
        scale = np.full(4, float(np.mean(leg.thigh + leg.shin)) * cm)
        scale[3] = float(np.mean(leg.shin)) * cm
        w_d = scale**2  # a radian of hip or knee costs what moving the ankle that far does
        near = edited * state.deviation()  # x₀: the fast solve's legs where edited
        problem = _Problem(joints, leg, solver.up, cm, w_d, w_s, slope=slope, near=near)
        out.append((problem, state))
    return out


def _shin(joints: Joints, parents, f: Foot) -> dict:
    """The leg's knee → ankle share: the ankle's offset in the knee's frame and the rotation
    from the knee to the ankle's parent, through the joints between them as the edit has
    them (a MakeHuman lowerleg02 twist): the ankle hangs from those, not from the knee."""
    if parents[f.ankle] == f.knee:
        return {"shin_offset": joints.local_translation(f.ankle), "below": None}
    knee_T = np.swapaxes(joints.rotation(f.knee), -1, -2)
    offset = np.einsum("fab,fb->fa", knee_T, joints.position(f.ankle) - joints.position(f.knee))
    return {"shin_offset": offset, "below": knee_T @ joints.rotation(parents[f.ankle])}


def _with_limits(solver, joints: Joints, leg: _Leg, state: _State) -> _Leg:
    """The leg with its knee bounds: not straighter than the fast solve (nor than
    REACH_MARGIN), and with joint limits on within the original's range (half its margin,
    so the heavy residual's slack stays inside the margin)."""
    flex_min = np.minimum(_leg_now(joints, leg, state)[-1], _straight(leg))
    flex_max = np.inf
    if solver.limits:
        knee = solver.knees[leg.foot.name]
        low, high = knee.bounds()
        flex_min = np.maximum(flex_min, low + knee.margin / 2)
        flex_max = high - knee.margin / 2
    return replace(leg, flex_min=flex_min, flex_max=flex_max)


def _straight(leg: _Leg) -> np.ndarray:
    """(F,) the flexion of a leg stretched to REACH_MARGIN of its length."""
    return _flexion_at(REACH_MARGIN * (leg.thigh + leg.shin), leg.thigh, leg.shin)


def linearise(problem: _Problem, state: _State, active) -> _Linear:
    """The residual rows, x and cost at ``state``; a pure function of its arguments.

    ``active``: the frames where the floor and the knee limit bound at the last accepted
    state; a limit binds where it did or where it is violated now.
    """
    rows, cost, now_active = _leg_residuals(problem, problem.leg, state, active)
    x = state.deviation()
    cost += np.sum(problem.w_d * (x - problem.near) ** 2)
    cost += problem.w_s * np.sum(np.diff(x, 2, axis=0) ** 2)
    return _Linear(tuple(rows), x, float(cost), now_active)


def _leg_residuals(problem: _Problem, leg: _Leg, state: _State, active):
    """The leg's contact, floor and knee-limit rows, their cost, and where limits bind."""
    n, cm, up = len(leg.planted), problem.cm, problem.up
    hip, knee, ankle, axis, flex = _leg_now(problem.joints, leg, state)
    d_om = -_skew(ankle - hip)  # d ankle / d ω
    d_th = np.cross(axis, ankle - knee)  # d ankle / d θ
    J = np.concatenate([d_om, d_th[:, :, None]], axis=2) * cm  # (F, 3, 4)
    cols = leg.columns
    err = (ankle - leg.target) * cm
    # The floor was taken under the target; on a tilted ground it moves with the ankle.
    low = (leg.floor + (ankle - leg.target) @ problem.slope - ankle[:, up]) * cm
    J_floor = J[:, up : up + 1] - np.einsum("a,fak->fk", problem.slope, J)[:, None]
    bent = leg.flex_min - flex
    over = flex - leg.flex_max
    # Past a bound by more than rounding: the fast solve leaves planted ankles on their floor
    # and knees on their limits, where the sign of 0 ± 1e-13 set which frames bound (a
    # change in the input's last digit moved a jog's optimized knees by 0.1-1.8 degrees).
    floor_on = active[0] | (low > BOUND_SLACK_CM)
    knee_on = active[1] | (bent > BOUND_SLACK_RAD) | (over > BOUND_SLACK_RAD)
    nearest = np.where(over > bent, -over, bent)  # toward the bound it is past (or nearer)
    shin = leg.shin * cm  # a radian of knee is a shin's length of ankle, in cm
    Jk = np.zeros((n, 1, 4))
    Jk[:, 0, 3] = shin
    rows = [
        _Residual(leg.planted, cols, J, -err, CONTACT_W),
        _Residual(floor_on, cols, J_floor, low[:, None], problem.limit_w),
        _Residual(knee_on, cols, Jk, (shin * nearest)[:, None], problem.limit_w),
    ]
    cost = CONTACT_W * np.sum(err[leg.planted] ** 2)
    knee_cost = np.sum((shin * np.maximum(bent, 0)) ** 2) + np.sum(
        (shin * np.maximum(over, 0)) ** 2
    )
    cost += problem.limit_w * (np.sum(np.maximum(low, 0) ** 2) + knee_cost)
    return rows, cost, (floor_on, knee_on)


def _local_rotations(problem: _Problem, state: _State, solver, foot_R) -> dict:
    """joint → (F, 3, 3) local rotations of the leg's hip, knee and ankle at ``state``."""
    joints, parents = problem.joints, solver.edited.skeleton.parents
    leg = problem.leg
    f = leg.foot
    out = {}
    hip_world = state.hip @ leg.hip_R
    out[f.hip] = np.swapaxes(joints.rotation(parents[f.hip]), -1, -2) @ hip_world
    bend = axis_angle_matrices(leg.hinge, state.bend)
    out[f.knee] = joints.local_rotation(f.knee) @ bend
    knee_world = hip_world @ leg.between @ out[f.knee]
    ankle_parent = knee_world if leg.below is None else knee_world @ leg.below
    out[f.ankle] = np.swapaxes(ankle_parent, -1, -2) @ foot_R[f.name]
    return out


def _leg_now(joints, leg: _Leg, state: _State):
    """Hip, knee, ankle (F, 3), the knee's world hinge axis and flexion, at ``state``."""
    f = leg.foot
    hip = joints.position(f.hip) + state.root
    hip_world = state.hip @ leg.hip_R
    knee = hip + np.einsum("fab,fb->fa", hip_world, leg.thigh_offset)
    bend = axis_angle_matrices(leg.hinge, state.bend)
    knee_world = hip_world @ (leg.knee_rest @ bend)
    ankle = knee + np.einsum("fab,fb->fa", knee_world, leg.shin_offset)
    axis = knee_world @ leg.hinge
    return hip, knee, ankle, axis, flexion_of(hip, knee, ankle, axis)


def _skew(v: np.ndarray) -> np.ndarray:
    S = np.zeros((*v.shape[:-1], 3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def _flexion_at(d, a, b) -> np.ndarray:
    cos = np.clip((a * a + b * b - d * d) / (2 * a * b), -1.0, 1.0)
    return np.pi - np.arccos(cos)


def _floor(solver, f, target, foot_R) -> np.ndarray:
    """(F,) lowest ankle height that keeps heel and toe above the ground (file units)."""
    c = solver.contacts
    toe_vec = solver._toe_vectors(f, foot_R)
    heel = c.ground_height(target) + c.heights[(f.name, "heel")]
    toe = c.ground_height(target + toe_vec) + c.heights[(f.name, "toe")] - toe_vec[:, solver.up]
    return np.maximum(heel, toe)


def _solve(lin: _Linear, problem: _Problem, lam: float = 0.0) -> np.ndarray:
    """The Gauss–Newton step dx (F, 4) of the linearised problem, by one banded solve.

    The normal matrix is written straight into ``solveh_banded``'s upper band form (the
    unknowns frame-major, so frame f's component c is row f·k + c): the per-frame blocks of
    the residuals and the deviation on offsets below k, the smoothness (DᵀD ⊗ I, D the
    second difference) on offsets 0, k and 2k."""
    w_d, w_s = problem.w_d, problem.w_s
    n, k = lin.x.shape
    blocks = np.zeros((n, k, k))
    rhs = np.zeros((n, k))
    for row in lin.rows:
        if not row.on.any():
            continue
        Jn, rn = row.J[row.on], row.r[row.on]
        frames = np.flatnonzero(row.on)
        blocks[frames] += row.w * np.einsum("fmi,fmj->fij", Jn, Jn)
        rhs[frames] += row.w * np.einsum("fmi,fm->fi", Jn, rn)
    blocks[:, np.arange(k), np.arange(k)] += (1.0 + lam) * w_d
    g = rhs - w_d * (lin.x - problem.near)
    band = 2 * k if n >= 3 else k - 1
    ab = np.zeros((band + 1, n * k))
    for d in range(k):  # within a frame: element (f·k + i, f·k + i + d)
        diag = np.zeros((n, k))
        diag[:, : k - d] = blocks[:, np.arange(k - d), np.arange(d, k)]
        ab[band - d, d:] = diag.reshape(-1)[: n * k - d]
    if n >= 3:
        smooth = _second_difference_normal(n)
        for m, values in enumerate(smooth):  # frame f with f + m, each component alike
            ab[band - m * k, m * k :] += w_s * np.repeat(values, k)
        g -= w_s * _dtd(lin.x)
    return solveh_banded(ab, g.reshape(-1), check_finite=False).reshape(n, k)


def _second_difference_normal(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The diagonals 0, 1, 2 of DᵀD, D the (n − 2, n) second difference (n ≥ 3)."""
    d0 = np.zeros(n)
    d0[: n - 2] += 1.0
    d0[1 : n - 1] += 4.0
    d0[2:] += 1.0
    d1 = np.zeros(n - 1)
    d1[: n - 2] -= 2.0
    d1[1:] -= 2.0
    return d0, d1, np.ones(n - 2)


def _dtd(x: np.ndarray) -> np.ndarray:
    """DᵀD x along frames (axis 0) for x (n, k), D the second difference."""
    y = x[:-2] - 2.0 * x[1:-1] + x[2:]
    out = np.zeros_like(x)
    out[:-2] += y
    out[1:-1] -= 2.0 * y
    out[2:] += y
    return out
