"""``rectify(mode="optimize")``: a spacetime least-squares polish of the fast result.

Glossary: F frames; per frame the unknowns x are the root offset r (3) from the edited
clip, and per leg the hip's world rotation from the edited one (rotation vector ω, 3) and
the knee's extra bend θ (1) about its hinge — 3 + 4·legs columns, frame-major.

Minimised (positions in cm):

    Σ w_c |ankle − target|² on planted frames (where the fast solve put them: its anchors)
  + Σ w_d |x − x_fast_root|²     (stay near the edited motion: hip, knee; the root near
                                  the fast solve's path, which carries the longer travel)
  + Σ w_s |Δ²x|²                 (the change is smooth in time)

subject to the ankle above its floor (heel and toe over the ground) and the knee not past
the fast solve's straightness and, with joint limits on, within the original's own flexion
range (signed, about the original's hinge: never backwards), all as heavy residuals on the
frames where they bind (an active set, re-checked after every Gauss–Newton step; the knees
are then put exactly inside their limits). The normal equations are banded
(two frames either side), so each step is one ``solveh_banded``: no dense matrix anywhere.
The foot keeps the fast solve's orientation.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy import sparse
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
FLOOR_TOL_CM = 0.05
PENALTY_ROUNDS = 3
# Per cm² of root offset from the fast solve's: a root offset moves the whole body (some 25
# joints), a hip rotation one leg, so the root costs what 25 joints moving that far do (at
# 1, the optimizer shifted an unedited clip's whole body 0.6-1.2 cm to ease its legs).
ROOT_W = 25.0
SMOOTH_S = 0.1  # seconds: time constant of the smoothness term (0.05: 1.5–1.9x jitter)
STEPS = 6  # Levenberg–Marquardt trials; a step is kept only if the cost falls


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
    planted: np.ndarray  # (F,) bool
    target: np.ndarray  # (F, 3) ankle targets of the fast solve
    floor: np.ndarray  # (F,) lowest ankle height
    flex_min: np.ndarray | None = None  # (F,) least knee flexion allowed
    flex_max: float = np.inf  # most knee flexion allowed (the joint limit)

    @property
    def columns(self) -> np.ndarray:
        """The unknowns this leg's residuals touch: the root's three, then its own four."""
        return np.r_[0:3, 3 + 4 * self.index : 7 + 4 * self.index]


@dataclass(frozen=True)
class _State:
    """A point of the search: the root offset (F, 3), per leg the hip's world rotation
    change Q (F, 3, 3) and the knee's extra bend θ (F,)."""

    root: np.ndarray
    hips: tuple[np.ndarray, ...]
    bends: tuple[np.ndarray, ...]

    def deviation(self) -> np.ndarray:
        """(F, k) x: root offset (file units), hip rotation vectors, knee bends."""
        parts = [self.root]
        for Q, theta in zip(self.hips, self.bends, strict=True):
            parts += [log_matrices(Q), theta[:, None]]
        return np.concatenate(parts, axis=1)

    def stepped(self, dx: np.ndarray) -> _State:
        hips = tuple(exp_rotvecs(dx[:, 3 + 4 * i : 6 + 4 * i]) @ Q for i, Q in enumerate(self.hips))
        bends = tuple(theta + dx[:, 6 + 4 * i] for i, theta in enumerate(self.bends))
        return _State(self.root + dx[:, :3], hips, bends)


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
    """Everything that stays fixed while the solver iterates."""

    joints: Joints  # of the edited clip
    legs: tuple[_Leg, ...]
    up: int
    cm: float  # centimetres per file unit
    w_d: np.ndarray  # (k,) deviation weights
    w_s: float  # smoothness weight
    prior: np.ndarray  # (F, k) x the deviation term pulls toward (the fast root shift, in cm)
    limit_w: float = LIMIT_W  # floors and knee limits
    slope: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (3,) ground rise per unit


@dataclass(frozen=True)
class _Linear:
    """The problem linearised at a state: residual rows, x, the cost, and which limits bind
    (per leg, floor and knee) — kept binding until the next accepted step."""

    rows: tuple[_Residual, ...]
    x: np.ndarray
    cost: float
    active: tuple[tuple[np.ndarray, np.ndarray], ...]


def optimize(solver, shift, targets, foot_R):
    """(shift, local rotations joint → (F, 3, 3)) refined from the fast solve's."""
    fast_local = solver.ik(shift, targets, foot_R)
    problem, state = _setup(solver, shift, targets, foot_R, fast_local)
    n = solver.edited.n_frames
    active = tuple((np.zeros(n, bool), np.zeros(n, bool)) for _ in problem.legs)
    lin = linearise(problem, state, active)
    state, lin = _descend(problem, state, lin)
    for _round in range(PENALTY_ROUNDS):
        if _floor_miss_cm(problem, state) <= FLOOR_TOL_CM:
            break
        problem = replace(problem, limit_w=10 * problem.limit_w)
        state, lin = _descend(problem, state, linearise(problem, state, lin.active))
    if solver.limits:
        state = _within_limits(problem, state, solver)
    return state.root, _local_rotations(problem, state, solver, foot_R)


def _descend(problem: _Problem, state: _State, lin: _Linear) -> tuple[_State, _Linear]:
    """STEPS Levenberg–Marquardt trials from ``state``; a step is kept if the cost falls."""
    n, k = len(state.root), 3 + 4 * len(problem.legs)
    lam = 1.0
    for _step in range(STEPS):
        trial = state.stepped(_solve(n, k, lin, problem, lam))
        t_lin = linearise(problem, trial, lin.active)
        if t_lin.cost < lin.cost:
            state, lin = trial, t_lin
            lam /= 3.0
        else:
            lam *= 10.0
    return state, lin


def _floor_miss_cm(problem: _Problem, state: _State) -> float:
    """The most any ankle is below its floor (cm, 0 when none is)."""
    miss = 0.0
    for leg in problem.legs:
        ankle = _leg_now(problem.joints, leg, state)[2]
        floor = leg.floor + (ankle - leg.target) @ problem.slope
        miss = max(miss, float(np.max(floor - ankle[:, problem.up])) * problem.cm)
    return miss


def _within_limits(problem: _Problem, state: _State, solver) -> _State:
    """The state with every knee's bend put inside its joint limit (the heavy residual
    leaves a little slack; the limit holds in every mode)."""
    bends = []
    for leg in problem.legs:
        flex = _leg_now(problem.joints, leg, state)[-1]
        knee = solver.prep.foot[leg.foot.name].knee
        bends.append(state.bends[leg.index] + knee.limit(flex) - flex)
    return replace(state, bends=tuple(bends))


def _setup(solver, shift, targets, foot_R, fast_local) -> tuple[_Problem, _State]:
    joints = solver.joints
    parents = solver.edited.skeleton.parents
    legs, hips, bends = [], [], []
    for i, f in enumerate(solver.feet):
        hip_R = joints.rotation(f.hip)
        parent_R = joints.rotation(parents[f.hip])
        hips.append(parent_R @ fast_local[f.hip] @ np.swapaxes(hip_R, -1, -2))  # vs edited
        hinge = solver.prep.foot[f.name].knee.hinge  # the original's, not the edited clip's
        # The fast knee: L_knee · R(axis, θ); recover θ from the fast local rotation.
        rel = np.swapaxes(joints.local_rotation(f.knee), -1, -2) @ fast_local[f.knee]
        bends.append(np.einsum("fa,a->f", log_matrices(rel), hinge))
        legs.append(
            _Leg(
                foot=f,
                index=i,
                hip_R=hip_R,
                hinge=hinge,
                thigh=np.linalg.norm(joints.position(f.knee) - joints.position(f.hip), axis=-1),
                shin=np.linalg.norm(joints.position(f.ankle) - joints.position(f.knee), axis=-1),
                thigh_offset=np.einsum(
                    "fba,fb->fa", hip_R, joints.position(f.knee) - joints.position(f.hip)
                ),
                between=np.swapaxes(hip_R, -1, -2) @ joints.rotation(parents[f.knee]),
                planted=solver.contacts.mask(f.name),
                target=targets[f.name],
                floor=_floor(solver, f, targets[f.name], foot_R[f.name]),
            )
        )
    state = _State(shift.copy(), tuple(hips), tuple(bends))
    cm = solver.contacts.scale_to_cm
    legs = [_with_limits(solver, joints, leg, state) for leg in legs]
    # Planted ankles stay where the fast solve put them: on the anchor where it reaches,
    # short of it where the reference's own leg fell short (an unedited clip keeps its
    # legs; chasing the anchor there would pull the root down).
    legs = [replace(leg, target=_leg_now(joints, leg, state)[2]) for leg in legs]
    scale = np.ones(3 + 4 * len(legs))
    for leg in legs:
        scale[3 + 4 * leg.index : 6 + 4 * leg.index] = float(np.mean(leg.thigh + leg.shin)) * cm
        scale[6 + 4 * leg.index] = float(np.mean(leg.shin)) * cm
    w_d = scale**2  # a radian of hip or knee costs what a leg's length of root does…
    w_d[:3] *= ROOT_W  # …before the root's weight for moving the whole body
    w_s = seconds_to_weight(SMOOTH_S, solver.fps, 2)
    prior = np.zeros((len(shift), len(scale)))
    prior[:, :3] = shift * cm
    ground = solver.contacts.ground_height
    slope = ground(np.eye(3)) - ground(np.zeros(3))  # a tilted plane: linear in x
    problem = _Problem(joints, tuple(legs), solver.up, cm, w_d, w_s, prior, slope=slope)
    return problem, state


def _with_limits(solver, joints: Joints, leg: _Leg, state: _State) -> _Leg:
    """The leg with its knee bounds: not straighter than the fast solve (nor than
    REACH_MARGIN), and with joint limits on within the original's range (half its margin,
    so the heavy residual's slack stays inside the margin)."""
    flex_min = np.minimum(_leg_now(joints, leg, state)[-1], _straight(leg))
    flex_max = np.inf
    if solver.limits:
        knee = solver.prep.foot[leg.foot.name].knee
        low, high = knee.bounds()
        flex_min = np.maximum(flex_min, low + knee.margin / 2)
        flex_max = high - knee.margin / 2
    return replace(leg, flex_min=flex_min, flex_max=flex_max)


def _straight(leg: _Leg) -> np.ndarray:
    """(F,) the flexion of a leg stretched to REACH_MARGIN of its length."""
    return _flexion_at(REACH_MARGIN * (leg.thigh + leg.shin), leg.thigh, leg.shin)


def linearise(problem: _Problem, state: _State, active) -> _Linear:
    """The residual rows, x and cost at ``state``; a pure function of its arguments.

    ``active``: per leg, the frames where the floor and the knee limit bound at the last
    accepted state; a limit binds where it did or where it is violated now.
    """
    rows, cost, now_active = [], 0.0, []
    for leg in problem.legs:
        leg_rows, leg_cost, leg_active = _leg_residuals(problem, leg, state, active[leg.index])
        rows += leg_rows
        cost += leg_cost
        now_active.append(leg_active)
    x = state.deviation()
    xs = x.copy()
    xs[:, :3] *= problem.cm
    cost += np.sum(problem.w_d * (xs - problem.prior) ** 2)
    cost += problem.w_s * np.sum(np.diff(xs - problem.prior, 2, axis=0) ** 2)
    return _Linear(tuple(rows), x, float(cost), tuple(now_active))


def _leg_residuals(problem: _Problem, leg: _Leg, state: _State, active):
    """One leg's contact, floor and knee-limit rows, their cost, and where limits bind."""
    n, cm, up = len(leg.planted), problem.cm, problem.up
    hip, knee, ankle, axis, flex = _leg_now(problem.joints, leg, state)
    d_om = -_skew(ankle - hip)  # d ankle / d ω
    d_th = np.cross(axis, ankle - knee)  # d ankle / d θ
    eye = np.broadcast_to(np.eye(3), (n, 3, 3))
    J = np.concatenate([eye, d_om, d_th[:, :, None]], axis=2) * cm  # (F, 3, 7)
    cols = leg.columns
    err = (ankle - leg.target) * cm
    # The floor was taken under the target; on a tilted ground it moves with the ankle.
    low = (leg.floor + (ankle - leg.target) @ problem.slope - ankle[:, up]) * cm
    J_floor = J[:, up : up + 1] - np.einsum("a,fak->fk", problem.slope, J)[:, None]
    bent = leg.flex_min - flex
    over = flex - leg.flex_max
    floor_on = active[0] | (low > 0)
    knee_on = active[1] | (bent > 0) | (over > 0)
    nearest = np.where(over > bent, -over, bent)  # toward the bound it is past (or nearer)
    shin = leg.shin * cm  # a radian of knee is a shin's length of ankle, in cm
    Jk = np.zeros((n, 1, 7))
    Jk[:, 0, 6] = shin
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
    """joint → (F, 3, 3) local rotations of each leg's hip, knee and ankle at ``state``."""
    joints, parents = problem.joints, solver.edited.skeleton.parents
    out = {}
    for leg in problem.legs:
        f = leg.foot
        hip_world = state.hips[leg.index] @ leg.hip_R
        out[f.hip] = np.swapaxes(joints.rotation(parents[f.hip]), -1, -2) @ hip_world
        bend = axis_angle_matrices(leg.hinge, state.bends[leg.index])
        out[f.knee] = joints.local_rotation(f.knee) @ bend
        knee_world = hip_world @ leg.between @ out[f.knee]
        out[f.ankle] = np.swapaxes(knee_world, -1, -2) @ foot_R[f.name]
    return out


def _leg_now(joints, leg: _Leg, state: _State):
    """Hip, knee, ankle (F, 3), the knee's world hinge axis and flexion, at ``state``."""
    f = leg.foot
    hip = joints.position(f.hip) + state.root
    hip_world = state.hips[leg.index] @ leg.hip_R
    knee = hip + np.einsum("fab,fb->fa", hip_world, leg.thigh_offset)
    bend = axis_angle_matrices(leg.hinge, state.bends[leg.index])
    knee_world = hip_world @ leg.between @ joints.local_rotation(f.knee) @ bend
    ankle = knee + np.einsum("fab,fb->fa", knee_world, joints.local_translation(f.ankle))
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


def _solve(n: int, k: int, lin: _Linear, problem: _Problem, lam: float = 0.0) -> np.ndarray:
    """The Gauss–Newton step dx (F, k) of the linearised problem, by one banded solve."""
    cm, w_d, w_s = problem.cm, problem.w_d, problem.w_s
    xs = lin.x.copy()
    xs[:, :3] *= cm  # root offsets in cm, like every other residual
    blocks = np.zeros((n, k, k))
    rhs = np.zeros((n, k))
    for row in lin.rows:
        if not row.on.any():
            continue
        Jn, rn = row.J[row.on], row.r[row.on]
        frames = np.flatnonzero(row.on)
        blocks[np.ix_(frames, row.cols, row.cols)] += row.w * np.einsum("fmi,fmj->fij", Jn, Jn)
        rhs[np.ix_(frames, row.cols)] += row.w * np.einsum("fmi,fm->fi", Jn, rn)
    # The root's unknown is in file units, every residual in cm: solve for it in cm.
    unit = np.ones(k)
    unit[:3] = 1.0 / cm
    H = sparse.bsr_matrix((blocks, np.arange(n), np.arange(n + 1)), shape=(n * k, n * k))
    U = sparse.diags(np.tile(unit, n))
    H = (U @ H.tocsr() @ U).tocsr()
    H = H + sparse.diags(np.tile((1.0 + lam) * w_d, n))
    g = (U @ rhs.reshape(-1)) - np.tile(w_d, n) * (xs - problem.prior).reshape(-1)
    D = sparse.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(n - 2, n)) if n >= 3 else None
    if D is not None:
        DD = sparse.kron((D.T @ D).tocsr(), sparse.diags(w_s * np.ones(k)))
        H = H + DD
        g = g - DD @ (xs - problem.prior).reshape(-1)
    band = 3 * k - 1
    ab = np.zeros((band + 1, n * k))
    Hc = H.tocsr()
    for d in range(band + 1):
        diag = Hc.diagonal(d)
        ab[band - d, d:] = diag
    dxs = solveh_banded(ab, g, check_finite=False).reshape(n, k)
    dxs[:, :3] /= cm
    return dxs
