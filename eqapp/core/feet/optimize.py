"""``rectify(mode="optimize")``: a spacetime least-squares polish of the fast result.

Glossary: F frames; per frame the unknowns x are the root offset r (3) from the edited
clip, and per leg the hip's world rotation from the edited one (rotation vector ω, 3) and
the knee's extra bend θ (1) about its hinge — 3 + 4·legs columns, frame-major.

Minimised (positions in cm):

    Σ w_c |ankle − target|² on planted frames (the fast solve's anchors, toe pivots included)
  + Σ w_d |x|²                   (stay near the edited motion: root, hip, knee)
  + Σ w_s |Δ²x|²                 (the change is smooth in time)

subject to the ankle above its floor (heel and toe over the ground) and the knee not past
the fast solve's straightness, both as heavy residuals on the frames where they bind (an
active set, re-checked after every Gauss–Newton step). The normal equations are banded
(two frames either side), so each step is one ``solveh_banded``: no dense matrix anywhere.
The foot keeps the fast solve's orientation.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.linalg import solveh_banded

from ..motion.rotations import axis_angle_matrices, exp_rotvecs, log_matrices
from .banded import seconds_to_weight
from .ik import REACH_MARGIN, knee_hinge

CONTACT_W = 1e4  # per cm²: planted ankles on their targets
LIMIT_W = 1e4  # floors and knee straightness, where they bind
ROOT_W = 1.0  # per cm² of root offset
SMOOTH_S = 0.1  # seconds: time constant of the smoothness term (0.05: 1.5–1.9x jitter)
STEPS = 6  # Levenberg–Marquardt trials; a step is kept only if the cost falls


def optimize(solver, shift, targets, foot_R):
    """(shift, local rotations joint → (F, 3, 3)) refined from the fast solve's."""
    e, feet, up = solver.e, solver.feet, solver.up
    cm = solver.contacts.scale_to_cm
    n, legs = solver.edited.n_frames, len(feet)
    k = 3 + 4 * legs
    fast_local = solver.ik(shift, targets, foot_R)
    parents = solver.edited.skeleton.parents
    state = {"r": shift.copy()}
    geo = []
    for i, f in enumerate(feet):
        parent_G = e.G(parents[f.hip])
        hip_G = e.G(f.hip)
        Q = parent_G @ fast_local[f.hip] @ np.swapaxes(hip_G, -1, -2)  # world, vs edited
        axis_local = knee_hinge(e.P(f.hip), e.P(f.knee), e.P(f.ankle), e.G(f.knee))
        # The fast knee: L_knee · R(axis, θ); recover θ from the fast local rotation.
        rel = np.swapaxes(e.L(f.knee), -1, -2) @ fast_local[f.knee]
        theta = np.einsum("fa,a->f", log_matrices(rel), axis_local)
        a = np.linalg.norm(e.T(f.knee), axis=-1)
        b = np.linalg.norm(e.T(f.ankle), axis=-1)
        state[i] = [Q, theta]
        geo.append((f, hip_G, axis_local, a, b))
    planted = [solver.contacts.mask(f.name) for f in feet]
    floor = [_floor(solver, f, targets[f.name], foot_R[f.name]) for f in feet]
    flex_min = []
    for i, (f, hip_G, axis_local, a, b) in enumerate(geo):
        flex = _leg_now(e, f, state, i, hip_G, axis_local, a, b)[-1]
        flex_min.append(np.minimum(flex, _flexion_at(REACH_MARGIN * (a + b), a, b)))
    w_s = seconds_to_weight(SMOOTH_S, solver.fps, 2)
    scale = np.ones(k)
    for i, (_, _, _, a, b) in enumerate(geo):
        scale[3 + 4 * i : 6 + 4 * i] = float(np.mean(a + b)) * cm
        scale[6 + 4 * i] = float(np.mean(b)) * cm
    w_d = ROOT_W * scale**2  # a radian of hip or knee costs what a leg's length of root does
    active = [(np.zeros(n, bool), np.zeros(n, bool)) for _ in feet]  # (floor, knee) binding
    lam = 1.0

    def linearise(state):
        rows, cost = [], 0.0
        for i, (f, hip_G, axis_local, a, b) in enumerate(geo):
            hip, knee, ankle, axis, flex = _leg_now(e, f, state, i, hip_G, axis_local, a, b)
            d_om = -_skew(ankle - hip)  # d ankle / d ω
            d_th = np.cross(axis, ankle - knee)  # d ankle / d θ
            eye = np.broadcast_to(np.eye(3), (n, 3, 3))
            J = np.concatenate([eye, d_om, d_th[:, :, None]], axis=2) * cm  # (F, 3, 7)
            cols = np.r_[0:3, 3 + 4 * i : 7 + 4 * i]
            err = (ankle - targets[f.name]) * cm
            rows.append((planted[i], cols, J, -err, CONTACT_W))
            low = (floor[i] - ankle[:, up]) * cm
            bent = flex_min[i] - flex
            floor_on = active[i][0] | (low > 0)
            knee_on = active[i][1] | (bent > 0)
            rows.append((floor_on, cols, J[:, up : up + 1], low[:, None], LIMIT_W))
            Jk = np.zeros((n, 1, 7))
            Jk[:, 0, 6] = 1.0
            rows.append((knee_on, cols, Jk, bent[:, None], LIMIT_W))
            cost += CONTACT_W * np.sum(err[planted[i]] ** 2)
            cost += LIMIT_W * (np.sum(np.maximum(low, 0) ** 2) + np.sum(np.maximum(bent, 0) ** 2))
            active[i] = (floor_on, knee_on)
        x = _deviation(state, feet)
        xs = x.copy()
        xs[:, :3] *= cm
        cost += np.sum(w_d * xs**2) + w_s * np.sum(np.diff(xs, 2, axis=0) ** 2)
        return rows, x, cost

    rows, x, cost = linearise(state)
    for _step in range(STEPS):
        dx = _solve(n, k, rows, w_d, w_s, x, cm, lam)
        trial = dict(state)
        _update(trial, dx, feet, exp_rotvecs)
        saved = list(active)
        t_rows, t_x, t_cost = linearise(trial)
        if t_cost < cost:
            state, rows, x, cost = trial, t_rows, t_x, t_cost
            lam /= 3.0
        else:
            active[:] = saved
            lam *= 10.0
    out = {}
    for i, (f, hip_G, axis_local, _, _) in enumerate(geo):
        Q, theta = state[i]
        Hg = Q @ hip_G
        out[f.hip] = np.swapaxes(e.G(parents[f.hip]), -1, -2) @ Hg
        out[f.knee] = e.L(f.knee) @ axis_angle_matrices(axis_local, theta)
        Kg = Hg @ out[f.knee]
        out[f.ankle] = np.swapaxes(Kg, -1, -2) @ foot_R[f.name]
    return state["r"], out


def _leg_now(e, f, state, i, hip_G, axis_local, a, b):
    """Hip, knee, ankle (F, 3), the knee's world hinge axis and flexion, at ``state``."""
    Q, theta = state[i]
    hip = e.P(f.hip) + state["r"]
    Hg = Q @ hip_G
    knee = hip + np.einsum("fab,fb->fa", Hg, e.T(f.knee))
    Kg = Hg @ e.L(f.knee) @ axis_angle_matrices(axis_local, theta)
    ankle = knee + np.einsum("fab,fb->fa", Kg, e.T(f.ankle))
    return hip, knee, ankle, Kg @ axis_local, _flexion(hip, knee, ankle, a, b)


def _skew(v: np.ndarray) -> np.ndarray:
    S = np.zeros((*v.shape[:-1], 3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def _flexion(hip, knee, ankle, a, b) -> np.ndarray:
    """Knee flexion from straight (radians), by the cosine rule on the leg triangle."""
    return _flexion_at(np.linalg.norm(ankle - hip, axis=-1), a, b)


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


def _deviation(state, feet) -> np.ndarray:
    """(F, k) the current x: root offset (cm later), hip rotation vectors, knee bends."""
    parts = [state["r"]]
    for i in range(len(feet)):
        Q, theta = state[i]
        parts += [log_matrices(Q), theta[:, None]]
    return np.concatenate(parts, axis=1)


def _update(state, dx, feet, exp) -> None:
    state["r"] = state["r"] + dx[:, :3]
    for i in range(len(feet)):
        Q, theta = state[i]
        state[i] = [exp(dx[:, 3 + 4 * i : 6 + 4 * i]) @ Q, theta + dx[:, 6 + 4 * i]]


def _solve(n, k, rows, w_d, w_s, x, cm, lam=0.0) -> np.ndarray:
    """The Gauss–Newton step dx (F, k) of the linearised problem, by one banded solve."""
    xs = x.copy()
    xs[:, :3] *= cm  # root offsets in cm, like every other residual
    blocks = np.zeros((n, k, k))
    rhs = np.zeros((n, k))
    for on, cols, J, r, w in rows:
        if not on.any():
            continue
        Jn, rn = J[on], r[on]
        idx = np.ix_(np.flatnonzero(on), cols, cols)
        blocks[idx] += w * np.einsum("fmi,fmj->fij", Jn, Jn)
        rhs[np.ix_(np.flatnonzero(on), cols)] += w * np.einsum("fmi,fm->fi", Jn, rn)
    # The root's unknown is in file units, every residual in cm: solve for it in cm.
    unit = np.ones(k)
    unit[:3] = 1.0 / cm
    H = sparse.bsr_matrix((blocks, np.arange(n), np.arange(n + 1)), shape=(n * k, n * k))
    U = sparse.diags(np.tile(unit, n))
    H = (U @ H.tocsr() @ U).tocsr()
    H = H + sparse.diags(np.tile((1.0 + lam) * w_d, n))
    g = (U @ rhs.reshape(-1)) - np.tile(w_d, n) * xs.reshape(-1)
    D = sparse.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(n - 2, n)) if n >= 3 else None
    if D is not None:
        DD = sparse.kron((D.T @ D).tocsr(), sparse.diags(w_s * np.ones(k)))
        H = H + DD
        g = g - DD @ xs.reshape(-1)
    band = 3 * k - 1
    ab = np.zeros((band + 1, n * k))
    Hc = H.tocsr()
    for d in range(band + 1):
        diag = Hc.diagonal(d)
        ab[band - d, d:] = diag
    dxs = solveh_banded(ab, g, check_finite=False).reshape(n, k)
    dxs[:, :3] /= cm
    return dxs
