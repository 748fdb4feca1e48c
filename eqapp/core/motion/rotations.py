"""The one home of rotation maths: Euler angles ↔ matrices ↔ quaternions ↔ rotation vectors,
the nearest Euler solution, angle wrap and unwrap.

Glossary: R rotation matrices (..., 3, 3); q quaternions (..., 4), scalar-last (x, y, z, w) as
scipy; v rotation vectors (..., 3), radians; M a mean rotation. An *order* such as "ZYX" names
intrinsic axes, R = Rz·Ry·Rx, as BVH composes its channels. Functions ending in ``_fl`` take
frames-last arrays (3, ...) and (3, 3, ...), see :mod:`eqapp.core.motion.kinematics`; their
frames-first twins are thin transposes of them, so each formula is written once.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

# scipy.spatial takes a second to import (it pulls in scipy.sparse): the functions that need
# Rotation import it when called, so `eqapp info` starts fast.
from .kinematics import cross_fl, dot_fl, unit_fl


def euler_from_entries(order: str, entry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Intrinsic Tait–Bryan angles (degrees) of R = R_i(a)·R_j(b)·R_k(c), b in [-90°, 90°],
    reading the matrix through ``entry(row, column)``
    (so frames-last, component-major arrays need no transpose)."""
    i, j, k = ("XYZ".index(a) for a in order)
    if len({i, j, k}) != 3:
        raise ValueError(f"rotation order {order} repeats an axis; BVH channels name each once")
    s = 1.0 if (j - i) % 3 == 1 else -1.0  # even permutation of XYZ
    sin_mid = np.asarray(s * entry(i, k))
    first = np.rad2deg(np.arctan2(-s * entry(j, k), entry(k, k)))
    mid = np.rad2deg(np.arcsin(np.clip(sin_mid, -1.0, 1.0)))
    last = np.rad2deg(np.arctan2(-s * entry(i, j), entry(i, i)))
    lock = np.abs(sin_mid) > _LOCK
    if lock.any():
        R = np.stack([np.stack([entry(a, b)[lock] for b in range(3)], -1) for a in range(3)], -2)
        first[lock], mid[lock], last[lock] = _locked_angles(order, R).T
    return first, mid, last


#: |sin b| past this is gimbal lock: the first and last angles are no longer separable from
#: the entries the closed form reads (they scale with cos b ≈ 1.4e-6 here).
_LOCK = 1.0 - 1e-12


def _locked_angles(order: str, R: np.ndarray) -> np.ndarray:
    """(N, 3) angles (degrees) of rotations (N, 3, 3) at gimbal lock: scipy's choice, which
    sets the last angle to zero (any split of the locked pair is the same rotation)."""
    from scipy.spatial.transform import Rotation

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*[Gg]imbal lock", category=UserWarning)
        return Rotation.from_matrix(R).as_euler(order.upper(), degrees=True)


def euler_to_matrices(order: str, degrees: np.ndarray) -> np.ndarray:
    """(..., 3, 3) matrices for intrinsic Euler angles (..., len(order)) in degrees.

    R = R_order[0] · R_order[1] · R_order[2], as BVH composes its channels. Equal to
    scipy's ``Rotation.from_euler(order.upper(), ...)`` (the tests check it) but several
    times faster: the product is expanded in closed form, skipping the zeros and ones of
    the elementary rotations, and this is the hot path of loading and of every slider drag.
    """
    degrees = np.asarray(degrees, dtype=np.float64)
    if degrees.shape[-1] != len(order):
        raise ValueError(
            f"order {order!r} needs {len(order)} angles per rotation; got {degrees.shape}"
        )
    entries = _euler_entries(order, np.moveaxis(degrees, -1, 0))
    out = np.empty((*degrees.shape[:-1], 3, 3))
    for a in range(3):
        for b in range(3):
            out[..., a, b] = entries[a][b]
    return out


def _euler_entries(order: str, degrees: np.ndarray) -> list[list]:
    """The nine entries of R = R_order[0] · ... for angles ``degrees`` (len(order), ...).

    Entries are arrays or the Python numbers 0 and 1 (where the product is exactly that).
    """
    order = order.upper()
    if not order:
        return [[1 if a == b else 0 for b in range(3)] for a in range(3)]
    rad = np.deg2rad(degrees)
    cos, sin = np.cos(rad), np.sin(rad)
    result = _elementary(order[0], cos[0], sin[0])
    for k in range(1, len(order)):
        result = _product(result, _elementary(order[k], cos[k], sin[k]))
    return result


def _elementary(axis: str, c: np.ndarray, s: np.ndarray) -> list[list]:
    i = "XYZ".index(axis)
    j, k = (i + 1) % 3, (i + 2) % 3
    R: list[list] = [[0, 0, 0], [0, 0, 0], [0, 0, 0]]
    R[i][i] = 1
    R[j][j] = c
    R[k][k] = c
    R[j][k] = -s
    R[k][j] = s
    return R


def _is_const(x, value: int) -> bool:
    return isinstance(x, int) and x == value


def _product(A: list[list], B: list[list]) -> list[list]:
    """A · B for 3×3 matrices of arrays and exact 0 / 1 entries, skipping the trivial terms."""
    out: list[list] = [[0, 0, 0], [0, 0, 0], [0, 0, 0]]
    for a in range(3):
        for b in range(3):
            acc = 0
            for k in range(3):
                x, y = A[a][k], B[k][b]
                if _is_const(x, 0) or _is_const(y, 0):
                    continue
                term = y if _is_const(x, 1) else x if _is_const(y, 1) else x * y
                acc = term if _is_const(acc, 0) else acc + term
            out[a][b] = acc
    return out


def matrices_to_quats(R: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    shape = R.shape[:-2]
    return Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat().reshape(*shape, 4)


def mean_quaternions(q: np.ndarray) -> np.ndarray:
    """(Jr, 4) per-joint mean of (F, Jr, 4) quaternions: the top eigenvector of Σ q qᵀ."""
    scatter = np.einsum("fja,fjb->jab", q, q)
    mean = np.linalg.eigh(scatter)[1][..., -1]
    return mean / np.linalg.norm(mean, axis=-1, keepdims=True)


def quaternion_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a ⊗ b for scalar-last quaternions (..., 4) (scipy's ``Rotation(a) * Rotation(b)``)."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = aw * bx + ax * bw + ay * bz - az * by
    out[..., 1] = aw * by - ax * bz + ay * bw + az * bx
    out[..., 2] = aw * bz + ax * by - ay * bx + az * bw
    out[..., 3] = aw * bw - ax * bx - ay * by - az * bz
    return out


def continuous_log(q: np.ndarray, mean_q: np.ndarray) -> np.ndarray:
    """(F, Jr, 3) v = log(M⁻¹ q), continuous over frames (angles may pass 180°)."""
    n_frames, n_joints = q.shape[:2]
    if n_frames == 0:
        return np.zeros((0, n_joints, 3))
    inverse = np.asarray(mean_q, dtype=np.float64) * (-1.0, -1.0, -1.0, 1.0)
    inverse /= np.linalg.norm(inverse, axis=-1, keepdims=True)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    rel = quaternion_product(inverse[None], q)
    flips = np.sum(rel[1:] * rel[:-1], axis=-1) < 0
    sign = np.cumprod(np.where(flips, -1.0, 1.0), axis=0)
    rel[1:] *= sign[..., None]
    rel *= np.where(rel[..., 3].mean(axis=0) < 0, -1.0, 1.0)[None, :, None]
    xyz, w = rel[..., :3], rel[..., 3]
    s = np.linalg.norm(xyz, axis=-1)
    angle = 2.0 * np.arctan2(s, w)
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = np.where(s > 1e-12, angle / s, 2.0 / w)
    return xyz * factor[..., None]


def compose_exp(mean_R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(F, Jr, 3, 3) M · exp(v) for (Jr, 3, 3) M and (F, Jr, 3) v."""
    out = compose_exp_fl(mean_R, v[..., 0].T, v[..., 1].T, v[..., 2].T)
    return out.transpose(3, 2, 0, 1)


def compose_exp_fl(mean_R: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """(3, 3, k, F) M · exp(v), frames last, for (k, 3, 3) M and v components x, y, z (k, F)."""
    from scipy.spatial.transform import Rotation

    mean_q = Rotation.from_matrix(np.asarray(mean_R).reshape(-1, 3, 3)).as_quat()
    out = np.empty((3, 3, *np.shape(x)))
    rotvec_matrices_fl(left_product_matrices(mean_q), x, y, z, out)
    return out


#: Rows of rotvec_matrices_fl's scratch (ROTVEC_SCRATCH_ROWS, k, F): e's five rows (its
#: components, sin(θ/2)/θ), then the product's four and the products of its components.
ROTVEC_SCRATCH_ROWS = 15


def left_product_matrices(mean_q: np.ndarray) -> np.ndarray:
    """(k, 4, 4) L with M ⊗ e = L · e for (k, 4) scalar-last mean quaternions M and any
    quaternion e (x, y, z, w): the left product by M, linear in e (rows: the product's x, y,
    z, w; columns: e's)."""
    px, py, pz, pw = np.asarray(mean_q, dtype=np.float64).reshape(-1, 4).T
    return np.stack(
        [
            np.stack([pw, -pz, py, px], -1),
            np.stack([pz, pw, -px, py], -1),
            np.stack([-py, px, pw, pz], -1),
            np.stack([-px, -py, -pz, pw], -1),
        ],
        -2,
    )


#: Series of h = 2 sin(θ/4)/θ in u = θ², highest power first, for Horner's rule:
#: (-1)^n u^n / (2 · 16^n (2n+1)!), n < 9. For θ <= π the first term left out is below 1e-19.
#: From it, sin²(θ/4) = h²u/4, so cos(θ/2) = 1 - h²u/2 and sin(θ/2)/θ = h·cos(θ/4), cos(θ/4) =
#: √(1 - h²u/4) >= √½ (well conditioned): one series of 9 terms on one row where the two of
#: 12 terms for cos(θ/2) and sin(θ/2)/θ were 44 passes over the joints' frames (0.6x the time,
#: within 2.5e-16 of cos(θ/2), 1 ulp of sin(θ/2)/θ; the half-angle formulas through libm's tan,
#: which numpy takes one value at a time, 1.5x as slow again).
_QUARTER_SERIES = np.array(
    [(-1.0) ** n / (2.0 * 16.0**n * math.factorial(2 * n + 1)) for n in range(8, -1, -1)]
)
#: Beyond this θ² the series' rounding grows (cosh θ/4 ulps): there tan(θ/4) as before.
_SERIES_LIMIT = np.pi**2


def _half_angles(u: np.ndarray, out: np.ndarray, tmp: np.ndarray | None = None) -> None:
    """``out`` (2, k, F) ← cos(θ/2), sin(θ/2)/θ of θ² = ``u`` (k, F); ``tmp`` (k, F) scratch."""
    w, h = out  # h: the series, then sin(θ/2)/θ
    c4 = np.empty(u.shape) if tmp is None else tmp
    # large angles (a few: gains above 1 on large turns): the maximum reads u once and writes
    # no mask where there are none (a NaN maximum, where NaNs may hide some, looks for them)
    far = None if u.max(initial=0.0) <= _SERIES_LIMIT else u > _SERIES_LIMIT
    np.multiply(u, _QUARTER_SERIES[0], out=h)
    for c in _QUARTER_SERIES[1:-1]:
        h += c
        h *= u
    h += _QUARTER_SERIES[-1]
    np.multiply(h, h, out=w)
    w *= u  # h²u = 4 sin²(θ/4)
    np.multiply(w, -0.25, out=c4)
    c4 += 1.0
    if far is None:
        np.sqrt(c4, out=c4)  # cos(θ/4)
    else:
        with np.errstate(invalid="ignore"):  # negative far out: those are replaced below
            np.sqrt(c4, out=c4)
    w *= -0.5
    w += 1.0  # cos(θ/2)
    h *= c4  # sin(θ/2)/θ
    if far is not None:
        theta = np.sqrt(u[far])
        t = np.tan(theta * 0.25)
        t2 = t * t
        c2 = 1.0 / (1.0 + t2)  # cos²(θ/4)
        out[0][far] = c2 * (1.0 - t2)  # cos(θ/2)
        out[1][far] = 2.0 * (t * c2) / np.maximum(theta, 1e-300)  # sin(θ/2) / θ


def rotvec_matrices_fl(
    L: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    out: np.ndarray,
    scratch: np.ndarray | None = None,
) -> np.ndarray:
    """Write M · exp(v) into ``out`` (3, 3, k, F), frames last: M by its left-product
    matrices ``L`` (k, 4, 4) (:func:`left_product_matrices`), v by its components x, y, z (k, F).

    e = (sin(θ/2) v/θ, cos(θ/2)) elementwise on rows of F values, sin(θ/2)/θ and cos(θ/2)
    from one series in θ² (:func:`_half_angles`: numpy's float64 tan, sin and cos take libm's
    one value at a time), q = M ⊗ e by one batched matrix product, then R(q) from the products
    of q's components (R_ab = qᵀ C_ab q, homogeneous: 26 passes, where the ten products of e's
    and a 9×10 matrix product per joint cost 1.6x the instructions).
    ``scratch``: (ROTVEC_SCRATCH_ROWS, k' >= k, F) for the temporaries (a caller that moves
    many times keeps one: fresh pages for them cost as much as their arithmetic).
    """
    k, n_frames = np.shape(x)
    if scratch is None:
        scratch = np.empty((ROTVEC_SCRATCH_ROWS, k, n_frames))
    rows = scratch[:, :k]
    # every ufunc writes a contiguous (k, F) block: into interleaved rows (a (k, 4, F)
    # array's [:, i]) numpy buffers and copies, and beside them it cannot rule out overlap.
    # e's components, then cos(θ/2) beside sin(θ/2)/θ; u and its temporary in rows that
    # are free until q is made
    e, u, tmp = rows[10:15], rows[8], rows[9]
    ex, ey, ez, _, t = e
    np.multiply(x, x, out=u)
    np.multiply(y, y, out=tmp)
    u += tmp
    np.multiply(z, z, out=tmp)
    u += tmp  # θ²
    _half_angles(u, e[3:], tmp)
    np.multiply(x, t, out=ex)
    np.multiply(y, t, out=ey)
    np.multiply(z, t, out=ez)
    q = rows[0:4]
    # per joint (4, 4)·(4, F), rows of stride k'·F: BLAS reads and writes them in place
    np.matmul(L, e[:4].transpose(1, 0, 2), out=q.transpose(1, 0, 2))
    _quaternion_matrices(q, rows[4:13], out)
    return out


def _quaternion_matrices(q: np.ndarray, rows: np.ndarray, out: np.ndarray) -> None:
    """``out`` (3, 3, k, F) ← R(q) of the quaternions ``q`` (4, k, F) (x, y, z, w), not
    assumed unit: the homogeneous form (w² + x² - y² - z² on the diagonal, 2(xy - zw) …
    off it); ``rows`` (9, k, F) scratch. Doubling is exact: 2x·y is 2(x·y) to the bit."""
    qx, qy, qz, qw = q
    xx, yy, zz, ww, x2, y2, z2, a, b = rows
    np.multiply(qx, qx, out=xx)
    np.multiply(qy, qy, out=yy)
    np.multiply(qz, qz, out=zz)
    np.multiply(qw, qw, out=ww)
    np.add(qx, qx, out=x2)
    np.add(qy, qy, out=y2)
    np.add(qz, qz, out=z2)
    np.subtract(ww, zz, out=a)
    np.subtract(xx, yy, out=b)
    np.add(a, b, out=out[0, 0])
    np.subtract(a, b, out=out[1, 1])
    np.add(ww, zz, out=a)
    np.add(xx, yy, out=b)
    np.subtract(a, b, out=out[2, 2])
    for (i, j), (m, n), (r, s) in (  # out[i, j], out[j, i] = 2mn ∓ 2rs
        ((0, 1), (x2, qy), (z2, qw)),
        ((1, 2), (y2, qz), (x2, qw)),
        ((2, 0), (z2, qx), (y2, qw)),
    ):
        np.multiply(m, n, out=a)
        np.multiply(r, s, out=b)
        np.subtract(a, b, out=out[i, j])
        np.add(a, b, out=out[j, i])


#: Joint-frames per step of euler_nearest_fl (a joint at least): its temporaries stay small.
_EULER_ELEMENTS = 2**18


def euler_nearest_fl(order: str, R: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(3, k, F) Euler channels (degrees) of matrices R (3, 3, k, F) in ``order``, frames last,
    following ``reference`` (3, k, F), in closed form on rows of F values.

    Of (a, b, c) and (a+180, 180−b, c+180), in whole turns nearest the reference, the closer
    per frame (the two squared distances differ by 2·180² − 360(|Δa| + |Δc|) + Δb'² − Δb²,
    Δ wrapped into ±180°); then the offset from the reference is unwrapped over frames.
    Over many joints of a long clip, a few joints at a time (the same values: per joint and
    frame, the unwrap per joint): its temporaries were 10x the (k, F) angles at once.
    """
    per_step = max(1, _EULER_ELEMENTS // max(R.shape[-1], 1))
    if R.shape[2] > per_step:
        out = np.empty(reference.shape)
        for start in range(0, R.shape[2], per_step):
            part = slice(start, start + per_step)
            out[:, part] = euler_nearest_fl(order, R[:, :, part], reference[:, part])
        return out
    i, j, k = ("XYZ".index(a) for a in order)
    if len({i, j, k}) != 3:
        raise ValueError(f"rotation order {order} repeats an axis; BVH channels name each once")
    s = 1.0 if (j - i) % 3 == 1 else -1.0  # even permutation of XYZ
    deg = 180.0 / np.pi
    D = np.empty(reference.shape)
    da, db, dc = D
    ra, rb, rc = reference
    # a = atan2(-s R_jk, R_kk), b = asin(s R_ik), c = atan2(-s R_ij, R_ii); atan2 and asin odd
    np.arctan2(R[j, k], R[k, k], out=da)
    da *= -s * deg
    np.clip(R[i, k], -1.0, 1.0, out=db)
    np.arcsin(db, out=db)
    db *= s * deg
    np.arctan2(R[i, j], R[i, i], out=dc)
    dc *= -s * deg
    lock = np.abs(R[i, k]) > _LOCK
    if lock.any():
        da[lock], db[lock], dc[lock] = _locked_angles(order, np.moveaxis(R[:, :, lock], -1, 0)).T
    alt = np.add(db, rb)
    np.subtract(180.0, alt, out=alt)  # the other solution's b − reference
    da -= ra
    db -= rb
    dc -= rc
    tmp = np.empty_like(alt)
    for d in (da, db, dc, alt):
        wrap_degrees_into(d, tmp)
    # pick the other solution where |Δa| + |Δc| > (2·180² + Δb'² − Δb²) / 360
    lhs = np.abs(da)
    np.abs(dc, out=tmp)
    lhs += tmp
    rhs = np.multiply(alt, alt)
    np.multiply(db, db, out=tmp)
    rhs -= tmp
    rhs *= 1.0 / 360.0
    rhs += 180.0
    pick = lhs > rhs
    np.copyto(db, alt, where=pick)
    for d in (da, dc):
        np.copysign(180.0, d, out=tmp)
        np.subtract(d, tmp, out=d, where=pick)
    unwrap_degrees_last(D)
    D += reference
    return D


def wrap_degrees_into(d: np.ndarray, tmp: np.ndarray) -> None:
    """Degrees into [-180, 180] (in place), whole turns by rounding."""
    np.multiply(d, 1.0 / 360.0, out=tmp)
    np.rint(tmp, out=tmp)
    tmp *= 360.0
    d -= tmp


def unwrap_degrees_last(D: np.ndarray) -> None:
    """np.unwrap(D, period=360, axis=-1) in place for values already in [-180, 180]."""
    if D.shape[-1] < 2:
        return
    step = np.subtract(D[..., 1:], D[..., :-1])
    if step.max() <= 180.0 and step.min() >= -180.0:
        return
    step *= 1.0 / 360.0
    np.rint(step, out=step)
    np.cumsum(step, axis=-1, out=step)
    step *= 360.0
    D[..., 1:] -= step


def align_angles(angles: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Shift ``angles`` (degrees) by whole turns to sit nearest ``reference``, continuously."""
    d = angles - reference
    d -= 360.0 * np.round(d / 360.0)
    return reference + np.unwrap(d, period=360.0, axis=0)


def unwrap_degrees(degrees: np.ndarray) -> np.ndarray:
    if degrees.shape[0] < 2:
        return np.array(degrees, dtype=np.float64)
    return np.unwrap(degrees, period=360.0, axis=0)


def log_fl(R: np.ndarray) -> np.ndarray:
    """(3, ...) rotation vectors of rotations (3, 3, ...); scipy only near a half turn."""
    from scipy.spatial.transform import Rotation

    v = 0.5 * np.stack([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    s = np.sqrt(dot_fl(v, v))
    theta = np.arctan2(s, c)
    out = v * np.where(s > 1e-12, theta / np.maximum(s, 1e-300), 1.0)
    far = c < -0.9  # within ~25° of a half turn the skew part loses precision
    if far.any():
        out[:, far] = Rotation.from_matrix(np.moveaxis(R[:, :, far], -1, 0)).as_rotvec().T
    return out


def exp_fl(v: np.ndarray) -> np.ndarray:
    """(3, 3, ...) rotations of rotation vectors (3, ...)."""
    angle = np.sqrt(dot_fl(v, v))
    safe = np.where(angle > 0, angle, 1.0)
    x_axis = np.array([1.0, 0.0, 0.0]).reshape(3, *([1] * angle.ndim))
    axis = np.where(angle > 0, v / safe, x_axis)
    return axis_angle_fl(axis, angle)


def axis_angle_fl(axis: np.ndarray, angle: np.ndarray, cos_sin=None) -> np.ndarray:
    """(3, 3, ...) rotations by ``angle`` (...) about unit ``axis`` (3, ...) or (3,);
    ``cos_sin``: the angle's (cos, sin) when already known (``angle`` then unused)."""
    c, s = (np.cos(angle), np.sin(angle)) if cos_sin is None else cos_sin
    axis = np.asarray(axis)
    if axis.ndim == 1:
        axis = axis.reshape(3, *([1] * np.ndim(c)))
    shape = np.broadcast_shapes(axis.shape[1:], np.shape(c))
    C = 1.0 - c
    R = np.empty((3, 3, *shape))
    for i in range(3):
        R[i, i] = c + axis[i] * axis[i] * C
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        sym = axis[i] * axis[j] * C
        skew = axis[k] * s
        np.subtract(sym, skew, out=R[i, j])
        np.add(sym, skew, out=R[j, i])
    return R


def rotation_between_fl(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3, 3, ...) shortest-arc rotations taking directions a (3, ...) to b (3, ...):
    c·I + [v]× + v vᵀ / (1 + c), v = â × b̂, c = â · b̂."""
    a, b = unit_fl(a), unit_fl(b)
    v = cross_fl(a, b)
    c = dot_fl(a, b)
    # Legs never swing by 180° within one solve; guard the division anyway.
    w = v * (1.0 / np.maximum(1.0 + c, 1e-12))
    R = np.empty((3, 3, *c.shape))
    for i in range(3):
        R[i, i] = c + v[i] * w[i]
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        sym = v[i] * w[j]
        np.subtract(sym, v[k], out=R[i, j])
        np.add(sym, v[k], out=R[j, i])
    return R


def rotate_about(v: np.ndarray, k: np.ndarray, angle, cos_sin=None) -> np.ndarray:
    """(..., F, 3) vectors v (F, 3) turned about unit axes k (F, 3) by ``angle`` (radians,
    (..., F) or broadcastable to it, e.g. a grid (A, 1)): Rodrigues' formula, no matrices
    built. ``cos_sin``: the angle's (cos, sin) when already known (``angle`` then unused).

    A component at a time (np.cross's products and differences, the terms summed in the
    formula's order): broadcast against (F, 3) rows, numpy ran its loops three elements at a
    time (3-4x slower on the foot roll's grid of 41 angles)."""
    if cos_sin is None:
        angle = np.asarray(angle, dtype=float)
        cos_sin = np.cos(angle), np.sin(angle)
    c, s = cos_sin
    kv = k[..., 0] * v[..., 0] + k[..., 1] * v[..., 1] + k[..., 2] * v[..., 2]
    one_c = 1 - c
    out = np.empty((*np.broadcast_shapes(np.shape(c), kv.shape), 3))
    for i, j, m in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        k_x_v = k[..., j] * v[..., m] - k[..., m] * v[..., j]
        np.add(v[..., i] * c + k_x_v * s, (k[..., i] * kv) * one_c, out=out[..., i])
    return out


# -- frames-first twins --------------------------------------------------------------------


def _to_fl(R: np.ndarray) -> np.ndarray:
    return np.moveaxis(R, (-2, -1), (0, 1))


def _from_fl(R: np.ndarray) -> np.ndarray:
    return np.moveaxis(R, (0, 1), (-2, -1))


def axis_angle_matrices(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations by ``angle`` (...) radians about unit ``axis`` (..., 3)."""
    axis = np.broadcast_to(axis, (*np.shape(angle), 3))
    return _from_fl(axis_angle_fl(np.moveaxis(axis, -1, 0), angle))


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(..., 3, 3) shortest-arc rotations taking directions a (..., 3) to b (..., 3)."""
    a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    return _from_fl(rotation_between_fl(np.moveaxis(a, -1, 0), np.moveaxis(b, -1, 0)))


def log_matrices(R: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors of rotations (..., 3, 3)."""
    return np.moveaxis(log_fl(_to_fl(R)), 0, -1)


def exp_rotvecs(v: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations of rotation vectors (..., 3)."""
    return _from_fl(exp_fl(np.moveaxis(np.asarray(v, dtype=float), -1, 0)))


# -- Euler channels ------------------------------------------------------------------------


def euler_to_quaternions(order: str, degrees: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions of intrinsic Euler angles (..., len(order)) in degrees.

    A product of one half-angle quaternion per channel: several times faster than the
    matrices and scipy's ``from_matrix``. The sign is whatever the product gives.
    """
    half = np.deg2rad(np.asarray(degrees, dtype=np.float64)) * 0.5
    cos, sin = np.cos(half), np.sin(half)
    q = None
    for i, axis in enumerate(order.upper()):
        e = np.zeros((*half.shape[:-1], 4))
        e[..., "XYZ".index(axis)] = sin[..., i]
        e[..., 3] = cos[..., i]
        q = e if q is None else quaternion_product(q, e)
    if q is None:
        q = np.zeros((*half.shape[:-1], 4))
        q[..., 3] = 1.0
    return q


def euler_fl(order: str, R: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
    """(3, k, F) Euler angles (degrees) of matrices (3, 3, k, F) in a three-axis ``order``.

    With ``reference`` (3, k, F) angles, the solution nearest them per frame
    (:func:`euler_nearest_fl`); without, the principal solution unwrapped over frames.
    """
    if reference is not None:
        return euler_nearest_fl(order, R, reference)
    angles = np.stack(euler_from_entries(order, lambda a, b: R[a, b]))
    if angles.shape[-1] > 1:
        angles = np.unwrap(angles, period=360.0, axis=-1)
    return angles
