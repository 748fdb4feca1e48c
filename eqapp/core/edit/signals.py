"""Motion ↔ filterable signals: the (F, n) matrix the wavelet bands are taken of, and back.

Glossary: F frames, J joints, Jr joints with rotation channels, n signal columns; q quaternions
(..., 4) scalar-last as scipy; R rotation matrices (..., 3, 3); M a joint's mean rotation;
v rotation vectors (log map, radians).

Each joint owns a contiguous run of columns: its rotation components first, then one column per
position channel it has (by axis, X Y Z).

- ``rotations="rotvec"`` (default): the joint's quaternions are made sign-continuous relative to
  its mean rotation M and mapped to v = log(M⁻¹ R). The log is taken with the angle
  2·atan2(|xyz|, w) of the *continuous* quaternion, so v stays continuous through 180° from the
  mean (scipy's ``as_rotvec`` would jump there). Back: R = M · exp(v). Gains then act around
  the mean pose, with no Euler wrap or gimbal jump.
- ``rotations="euler"`` (paper-faithful): each rotation channel, unwrapped over frames, minus its
  mean.
- Translations: a root's horizontal axes keep a least-squares line aside (the travel), so a
  clip's ends do not ring; every other position channel (the root's height too) keeps its mean.

The inverse writes BVH Euler channels that follow the template clip's convention: per frame the
Euler solution (of the two, and whole turns) nearest the reference channels, then made
continuous, so with every gain 1 the channels come back as they were, wraps and all.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ..motion.motion import Motion, euler_channels
from ..motion.rotations import euler_from_entries
from ..motion.skeleton import Skeleton
from ..motion.units import guess_units

ROTATION_MODES = ("rotvec", "euler")
_AXES = "XYZ"


class SignalMap:
    """The map between a clip and its (F, n) signal matrix, and back.

    ``signals`` holds the clip's own signals. :meth:`signals_of` expresses another clip (same
    joint names) in this map's frame (its means and travel line), so bands of several clips can
    be mixed and mapped back through one map.
    """

    def __init__(self, motion: Motion, rotations: str = "rotvec", up_axis: str | None = None):
        if rotations not in ROTATION_MODES:
            raise ValueError(f"unknown rotations mode {rotations!r}; use 'rotvec' or 'euler'")
        self.motion = motion
        self.rotations = rotations
        sk = self.skeleton = motion.skeleton
        if up_axis is None:
            up_axis = guess_units(motion).up_axis
        self.up_index = "xyz".index(up_axis.lower())
        self._layout()
        self._reference_quantities()
        self.signals = self.signals_of(motion)
        self.signals.setflags(write=False)
        self._own_q = None
        self.joint_names = sk.names

    # -- layout -----------------------------------------------------------------------------

    def _layout(self) -> None:
        sk = self.skeleton
        columns, labels, col_joint = [], [], []
        rot_cols, rot_joints, euler_cols, euler_chan = [], [], [], []
        t_cols, t_joint, t_axis, t_chan = [], [], [], []
        n = 0
        for j in range(sk.n_joints):
            order = sk.rotation_orders[j]
            mine: list[int] = []
            if order:
                if self.rotations == "rotvec":
                    rot_joints.append(j)
                    rot_cols.append([n, n + 1, n + 2])
                    labels.append(["rotvec.x", "rotvec.y", "rotvec.z"])
                    k = 3
                else:
                    k = len(order)
                    euler_cols.extend(range(n, n + k))
                    euler_chan.extend(sk.rotation_columns[j].tolist())
                    labels.append([f"{a}rotation" for a in order])
                mine.extend(range(n, n + k))
                n += k
            else:
                labels.append([])
            for axis, chan in sorted(sk.position_columns[j].items()):
                t_cols.append(n)
                t_joint.append(j)
                t_axis.append(axis)
                t_chan.append(chan)
                labels[-1].append(f"{_AXES[axis]}position")
                mine.append(n)
                n += 1
            columns.append(np.array(mine, dtype=np.intp))
            col_joint.extend([j] * len(mine))
        self.n_signals = n
        self.joint_columns = tuple(columns)
        self.labels = tuple(labels)
        self.column_joint = np.array(col_joint, dtype=np.intp)
        self._rot_joints = np.array(rot_joints, dtype=np.intp)
        self._rot_cols = np.array(rot_cols, dtype=np.intp).reshape(-1, 3)
        self._euler_cols = np.array(euler_cols, dtype=np.intp)
        self._euler_chan = np.array(euler_chan, dtype=np.intp)
        self._t_cols = np.array(t_cols, dtype=np.intp)
        self._t_joint = np.array(t_joint, dtype=np.intp)
        self._t_axis = np.array(t_axis, dtype=np.intp)
        self._t_chan = np.array(t_chan, dtype=np.intp)
        roots = sk.parents[self._t_joint] < 0
        self.translation_columns = self._t_cols
        #: signal columns of the root's translation (the ones ``root_gains`` act on)
        self.root_translation_columns = self._t_cols[roots]
        self._travel = roots & (self._t_axis != self.up_index)

    def _reference_quantities(self) -> None:
        m = self.motion
        frames = np.arange(m.n_frames, dtype=np.float64)
        if self.rotations == "rotvec" and len(self._rot_joints):
            self._own_q = local_quaternions(m)  # reused by signals_of(m) just after
            q = self._own_q[:, self._rot_joints]
            self._mean_q = _mean_quaternions(q)
            self._mean_R = Rotation.from_quat(self._mean_q).as_matrix()
        elif self.rotations == "euler" and len(self._euler_cols):
            self._euler_mean = _unwrap(m.channels[:, self._euler_chan]).mean(axis=0)
        x = m.channels[:, self._t_chan]
        line = np.zeros((2, len(self._t_cols)))
        if m.n_frames:
            line[0] = x.mean(axis=0)
        if m.n_frames > 1 and self._travel.any():
            slope, icept = np.polyfit(frames, x[:, self._travel], 1)
            line[0, self._travel] = icept
            line[1, self._travel] = slope
        self._t_line = line

    # -- forward ----------------------------------------------------------------------------

    def signals_of(self, other: Motion, strict: bool = True) -> np.ndarray:
        """(F_other, n) signals of ``other`` in this map's frame, matching joints by name.

        ``strict=False`` leaves the columns of joints ``other`` lacks at zero (no motion).
        """
        index = _joint_index(self.skeleton, other.skeleton, strict)
        n_frames = other.n_frames
        out = np.zeros((n_frames, self.n_signals))
        if self.rotations == "rotvec" and len(self._rot_joints):
            own = getattr(self, "_own_q", None) if other is self.motion else None
            q = _other_quaternions(other, index[self._rot_joints], own)
            out[:, self._rot_cols] = _continuous_log(q, self._mean_q)
        elif self.rotations == "euler" and len(self._euler_cols):
            out[:, self._euler_cols] = self._euler_signals(other, index)
        if len(self._t_cols):
            x = _other_translations(other, index[self._t_joint], self._t_axis)
            out[:, self._t_cols] = x - self._trend(n_frames)
        for j in np.flatnonzero(index < 0):
            out[:, self.joint_columns[j]] = 0.0
        return out

    def _euler_signals(self, other: Motion, index: np.ndarray) -> np.ndarray:
        sk, osk = self.skeleton, other.skeleton
        chans = np.zeros(len(self._euler_chan), dtype=np.intp)
        present = np.ones(len(self._euler_chan), dtype=bool)
        k = 0
        for j in range(sk.n_joints):
            order = sk.rotation_orders[j]
            if not order:
                continue
            oj = index[j]
            other_order = osk.rotation_orders[oj] if oj >= 0 else ""
            if oj >= 0 and other_order != order:
                raise ValueError(
                    f"joint {sk.names[j]!r} rotates in order {order} here and {other_order} in "
                    "the other clip; use rotations='rotvec' to mix them"
                )
            for i in range(len(order)):
                present[k] = oj >= 0
                chans[k] = osk.rotation_columns[oj][i] if oj >= 0 else 0
                k += 1
        x = _unwrap(other.channels[:, chans])
        x += 360.0 * np.round((self._euler_mean - x.mean(axis=0)) / 360.0)
        x -= self._euler_mean
        x[:, ~present] = 0.0
        return x

    def _trend(self, n_frames: int) -> np.ndarray:
        frames = np.arange(n_frames, dtype=np.float64)[:, None]
        return self._t_line[0] + self._t_line[1] * frames

    # -- inverse ----------------------------------------------------------------------------

    def local_rotations(self, S: np.ndarray) -> np.ndarray:
        """(F, J, 3, 3) local rotations of the signals ``S`` (identity for joints without)."""
        n_frames = S.shape[0]
        if self.rotations == "euler":
            return _euler_motion(self, S).local_matrices()
        R = np.empty((n_frames, self.skeleton.n_joints, 3, 3))
        R[:] = np.eye(3)
        if len(self._rot_joints):
            R[:, self._rot_joints] = _compose_exp(self._mean_R, S[:, self._rot_cols])
        return R

    def local_translations(self, S: np.ndarray) -> np.ndarray:
        """(F, J, 3): OFFSETs, with the position channels' values put in."""
        n_frames = S.shape[0]
        t = np.empty((n_frames, self.skeleton.n_joints, 3))
        t[:] = self.skeleton.offsets
        if len(self._t_cols):
            t[:, self._t_joint, self._t_axis] = S[:, self._t_cols] + self._trend(n_frames)
        return t

    def to_motion(
        self,
        S: np.ndarray,
        reference_channels: np.ndarray | None = None,
        frame_time: float | None = None,
    ) -> Motion:
        """The clip of signals ``S`` (F, n), on this map's skeleton.

        ``reference_channels`` (F, C): the Euler channels follow their convention (branch and
        whole turns); by default the map's own clip when the frame counts match.
        """
        m = self.motion
        n_frames = S.shape[0]
        if reference_channels is None and n_frames == m.n_frames:
            reference_channels = m.channels
        frame_time = m.frame_time if frame_time is None else frame_time
        t = self.local_translations(S)
        if self.rotations == "euler":
            channels = np.zeros((n_frames, self.skeleton.n_channels))
            rot = self._euler_mean + S[:, self._euler_cols]
            if reference_channels is not None:
                rot = align_angles(rot, reference_channels[:, self._euler_chan])
            channels[:, self._euler_chan] = rot
            R = None
        else:
            R = self.local_rotations(S)
            channels = matrices_to_channels(self.skeleton, R, reference_channels)
        channels[:, self._t_chan] = t[:, self._t_joint, self._t_axis]
        out = Motion(self.skeleton, frame_time, channels, source=m.source)
        if R is not None:
            R.setflags(write=False)
            out._cache["local_R"] = R
        t.setflags(write=False)
        out._cache["local_t"] = t
        return out


def build_motion(
    template: Motion,
    R: np.ndarray,
    t: np.ndarray,
    reference_channels: np.ndarray | None,
    frame_time: float,
) -> Motion:
    """A clip on ``template``'s skeleton from local rotations (F, J, 3, 3) and translations."""
    sk = template.skeleton
    channels = matrices_to_channels(sk, R, reference_channels)
    for j, columns in enumerate(sk.position_columns):
        for axis, column in columns.items():
            channels[:, column] = t[:, j, axis]
    out = Motion(sk, frame_time, channels, source=template.source)
    R = np.array(R)
    t = np.array(t)
    for key, value in (("local_R", R), ("local_t", t)):
        value.setflags(write=False)
        out._cache[key] = value
    return out


def _euler_motion(smap: SignalMap, S: np.ndarray) -> Motion:
    channels = np.zeros((S.shape[0], smap.skeleton.n_channels))
    channels[:, smap._euler_chan] = smap._euler_mean + S[:, smap._euler_cols]
    return Motion(smap.skeleton, smap.motion.frame_time, channels)


# -- rotations ---------------------------------------------------------------------------------


def _mean_quaternions(q: np.ndarray) -> np.ndarray:
    """(Jr, 4) per-joint mean of (F, Jr, 4) quaternions: the top eigenvector of Σ q qᵀ."""
    scatter = np.einsum("fja,fjb->jab", q, q)
    mean = np.linalg.eigh(scatter)[1][..., -1]
    return mean / np.linalg.norm(mean, axis=-1, keepdims=True)


def local_quaternions(motion: Motion) -> np.ndarray:
    """(F, J, 4) the clip's local rotations as scalar-last quaternions, either sign.

    The clip's own (cached) ones when it has them; else straight from the Euler channels, a
    product of one half-angle quaternion per channel, several times faster than the
    matrices and scipy's ``from_matrix``. Everything here is sign-blind (means by
    eigenvector, logs made continuous), so the sign convention does not matter.
    """
    cached = motion._cache.get("local_q")
    if cached is not None:
        return cached
    sk = motion.skeleton
    out = np.zeros((motion.n_frames, sk.n_joints, 4))
    out[..., 3] = 1.0
    groups: dict[str, list[int]] = {}
    for j, order in enumerate(sk.rotation_orders):
        if order:
            groups.setdefault(order, []).append(j)
    for order, joints in groups.items():
        columns = np.stack([sk.rotation_columns[j] for j in joints], axis=1)  # (n, k)
        half = np.deg2rad(motion.channels[:, columns]) * 0.5  # (F, n, k)
        cos, sin = np.cos(half), np.sin(half)
        q = None
        for i, axis in enumerate(order):
            e = np.zeros((*cos.shape[::2], 4))
            e[..., "XYZ".index(axis)] = sin[:, i]
            e[..., 3] = cos[:, i]
            q = e if q is None else _quaternion_product(q, e)
        out[:, joints] = q
    return out


def _quaternion_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a ⊗ b for scalar-last quaternions (..., 4) (scipy's ``Rotation(a) * Rotation(b)``)."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = aw * bx + ax * bw + ay * bz - az * by
    out[..., 1] = aw * by - ax * bz + ay * bw + az * bx
    out[..., 2] = aw * bz + ax * by - ay * bx + az * bw
    out[..., 3] = aw * bw - ax * bx - ay * by - az * bz
    return out


def _continuous_log(q: np.ndarray, mean_q: np.ndarray) -> np.ndarray:
    """(F, Jr, 3) v = log(M⁻¹ q), continuous over frames (angles may pass 180°)."""
    n_frames, n_joints = q.shape[:2]
    if n_frames == 0:
        return np.zeros((0, n_joints, 3))
    inverse = np.asarray(mean_q, dtype=np.float64) * (-1.0, -1.0, -1.0, 1.0)
    inverse /= np.linalg.norm(inverse, axis=-1, keepdims=True)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    rel = _quaternion_product(inverse[None], q)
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


def _compose_exp(mean_R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(F, Jr, 3, 3) M · exp(v) for (Jr, 3, 3) M and (F, Jr, 3) v."""
    out = compose_exp_fl(mean_R, v[..., 0].T, v[..., 1].T, v[..., 2].T)
    return out.transpose(3, 2, 0, 1)


def compose_exp_fl(mean_R: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """(3, 3, k, F) M · exp(v), frames last, for (k, 3, 3) M and v components x, y, z (k, F)."""
    mean_q = Rotation.from_matrix(np.asarray(mean_R).reshape(-1, 3, 3)).as_quat()
    out = np.empty((3, 3, *np.shape(x)))
    rotvec_matrices_fl(rotvec_coefficients(mean_q), x, y, z, out)
    return out


#: The ten products e_m·e_n of a quaternion's components (x, y, z, w order) that
#: :func:`rotvec_matrices_fl` expands a rotation matrix over.
_PAIRS = ((0, 0), (1, 1), (2, 2), (3, 3), (0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))


def _matrix_forms() -> np.ndarray:
    """(3, 3, 4, 4) symmetric C with R(q)_ab = qᵀ C_ab q for a unit quaternion q (x, y, z, w)."""
    C = np.zeros((3, 3, 4, 4))
    C[0, 0] = np.diag([1.0, -1.0, -1.0, 1.0])
    C[1, 1] = np.diag([-1.0, 1.0, -1.0, 1.0])
    C[2, 2] = np.diag([-1.0, -1.0, 1.0, 1.0])
    # R_ab = 2(q_a q_b ± w q_c) off the diagonal, (a, b, c) a permutation of (x, y, z)
    for a, b, c, sign in (
        (0, 1, 2, -1.0),
        (1, 0, 2, 1.0),
        (0, 2, 1, 1.0),
        (2, 0, 1, -1.0),
        (1, 2, 0, -1.0),
        (2, 1, 0, 1.0),
    ):
        M = C[a, b]
        M[a, b] = M[b, a] = 1.0
        M[3, c] = M[c, 3] = sign
    return C


def rotvec_coefficients(mean_q: np.ndarray) -> np.ndarray:
    """(k, 9, 10) K with M · exp(v) = K · (the ten products of e's components) per frame, for
    (k, 4) scalar-last mean quaternions M and e = (sin(θ/2) v/θ, cos(θ/2)) the quaternion of v.

    M ⊗ e is linear in e (a 4×4 matrix L of M), the rotation matrix of a unit quaternion q
    quadratic in q (R_ab = qᵀ C_ab q), so R_ab = eᵀ (Lᵀ C_ab L) e: one small matrix product.
    """
    px, py, pz, pw = np.asarray(mean_q, dtype=np.float64).reshape(-1, 4).T
    L = np.stack(  # rows: (M ⊗ e)_x, _y, _z, _w; columns: e_x, e_y, e_z, e_w
        [
            np.stack([pw, -pz, py, px], -1),
            np.stack([pz, pw, -px, py], -1),
            np.stack([-py, px, pw, pz], -1),
            np.stack([-px, -py, -pz, pw], -1),
        ],
        -2,
    )
    Q = np.einsum("kcm,abcd,kdn->kabmn", L, _matrix_forms(), L)
    K = np.empty((len(px), 9, len(_PAIRS)))
    for i, (m, n) in enumerate(_PAIRS):
        K[:, :, i] = (Q[..., m, n] if m == n else Q[..., m, n] + Q[..., n, m]).reshape(-1, 9)
    return K


def rotvec_matrices_fl(
    K: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray, out: np.ndarray
) -> np.ndarray:
    """Write M · exp(v) into ``out`` (3, 3, k, F), frames last: M by its coefficients
    ``K`` (k, 9, 10) (:func:`rotvec_coefficients`), v by its components x, y, z (k, F).

    e = (sin(θ/2) v/θ, cos(θ/2)) elementwise on rows of F values, sin(θ/2) and cos(θ/2) from
    one tan(θ/4) (half-angle identities; numpy's tan is several times faster than its sin and
    cos), then the ten products of e's components and one batched matrix product with K.
    """
    k, n_frames = np.shape(x)
    P = np.empty((k, len(_PAIRS), n_frames))
    e = np.empty((4, k, n_frames))
    ex, ey, ez, ew = e
    theta, tmp = P[:, 0], P[:, 1]  # scratch until the products are written
    np.multiply(x, x, out=theta)
    np.multiply(y, y, out=tmp)
    theta += tmp
    np.multiply(z, z, out=tmp)
    theta += tmp
    np.sqrt(theta, out=theta)
    t = np.multiply(theta, 0.25, out=ex)
    np.tan(t, out=t)
    np.multiply(t, t, out=tmp)  # tan²(θ/4)
    np.add(tmp, 1.0, out=ew)
    np.reciprocal(ew, out=ew)  # cos²(θ/4)
    t *= ew
    np.subtract(1.0, tmp, out=tmp)
    ew *= tmp  # cos(θ/2)
    np.maximum(theta, 1e-300, out=theta)  # θ = 0 only where v = 0: any finite factor does
    t /= theta
    t += t  # sin(θ/2) / θ
    np.multiply(z, t, out=ez)
    np.multiply(y, t, out=ey)
    np.multiply(x, t, out=ex)
    for i, (m, n) in enumerate(_PAIRS):
        np.multiply(e[m], e[n], out=P[:, i])
    # out (3, 3, k, F) seen as (k, 9, F): a view whenever out's (3, 3) axes merge
    target = out.transpose(2, 0, 1, 3).reshape(k, 9, n_frames)
    if np.shares_memory(target, out):
        np.matmul(K, P, out=target)
    else:
        out[...] = np.matmul(K, P).reshape(k, 3, 3, n_frames).transpose(1, 2, 0, 3)
    return out


def euler_nearest_fl(order: str, R: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(3, k, F) Euler channels (degrees) of matrices R (3, 3, k, F) in ``order``, frames last,
    following ``reference`` (3, k, F): :func:`nearest_solution` in closed form.

    Of (a, b, c) and (a+180, 180−b, c+180), in whole turns nearest the reference, the closer
    per frame (the two squared distances differ by 2·180² − 360(|Δa| + |Δc|) + Δb'² − Δb²,
    Δ wrapped into ±180°); then the offset from the reference is unwrapped over frames.
    """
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
    alt = np.add(db, rb)
    np.subtract(180.0, alt, out=alt)  # the other solution's b − reference
    da -= ra
    db -= rb
    dc -= rc
    tmp = np.empty_like(alt)
    for d in (da, db, dc, alt):
        _wrap_into(d, tmp)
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
    _unwrap_last(D)
    D += reference
    return D


def _wrap_into(d: np.ndarray, tmp: np.ndarray) -> None:
    """Degrees into [-180, 180] (in place), whole turns by rounding."""
    np.multiply(d, 1.0 / 360.0, out=tmp)
    np.rint(tmp, out=tmp)
    tmp *= 360.0
    d -= tmp


def _unwrap_last(D: np.ndarray) -> None:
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


def matrices_to_channels(
    skeleton: Skeleton, R: np.ndarray, reference: np.ndarray | None = None
) -> np.ndarray:
    """(F, C) Euler channels (degrees, each joint's own order) of local rotations (F, J, 3, 3).

    With ``reference`` (F, C) channels, each frame takes the Euler solution nearest them (of
    the two a Tait–Bryan order has, and whole turns), then the difference is made continuous;
    without, the principal solution unwrapped over frames. Position columns are left at zero.
    """
    n_frames = R.shape[0]
    out = np.zeros((n_frames, skeleton.n_channels))
    partial = []
    for j, order in enumerate(skeleton.rotation_orders):
        if order and len(order) < 3:
            partial.append(j)
    for order, joints in _three_axis_groups(skeleton).items():
        columns = np.stack([skeleton.rotation_columns[j] for j in joints])  # (k, 3)
        first, mid, last = _euler_from_matrices(order, R[:, joints])
        if reference is None:
            angles = _unwrap(np.stack([first, mid, last], axis=-1))
        else:
            angles = nearest_solution(first, mid, last, reference[:, columns])
        out[:, columns] = angles
    if partial:
        quats = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat().reshape(n_frames, -1, 4)
        full = euler_channels(skeleton, quats, reference)
        for j in partial:
            cols = skeleton.rotation_columns[j]
            out[:, cols] = full[:, cols]
            if reference is not None:
                out[:, cols] = align_angles(out[:, cols], reference[:, cols])
    return out


def _three_axis_groups(skeleton: Skeleton) -> dict[str, np.ndarray]:
    groups: dict[str, list[int]] = {}
    for j, order in enumerate(skeleton.rotation_orders):
        if len(order) == 3:
            groups.setdefault(order, []).append(j)
    return {order: np.array(joints) for order, joints in groups.items()}


def _euler_from_matrices(order: str, R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Intrinsic Tait–Bryan angles (degrees) of R = R_i(a)·R_j(b)·R_k(c), b in [-90°, 90°]."""
    return euler_from_entries(order, lambda a, b: R[..., a, b])


def nearest_solution(
    first: np.ndarray, mid: np.ndarray, last: np.ndarray, reference: np.ndarray
) -> np.ndarray:
    """(F, k, 3): of (a, b, c) and (a+180, 180−b, c+180), in whole turns nearest ``reference``
    (F, k, 3), the closer per frame; then the offset from the reference is unwrapped over
    frames. ``first``, ``mid``, ``last``: (F, k) degrees."""
    ref = [reference[..., i] for i in range(3)]
    d0 = [_wrap(first - ref[0]), _wrap(mid - ref[1]), _wrap(last - ref[2])]
    d1 = [_wrap(first + 180.0 - ref[0]), _wrap(180.0 - mid - ref[1]), _wrap(last + 180.0 - ref[2])]
    cost0 = d0[0] * d0[0] + d0[1] * d0[1] + d0[2] * d0[2]
    cost1 = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
    pick = cost1 < cost0
    out = np.empty(reference.shape)
    for i in range(3):
        d = np.where(pick, d1[i], d0[i])
        out[..., i] = ref[i] + _unwrap_fast(d)
    return out


def _wrap(d: np.ndarray) -> np.ndarray:
    """Degrees into [-180, 180], in place (whole turns by rounding: far faster than np.mod)."""
    _wrap_into(d, np.empty_like(d))
    return d


def _unwrap_fast(d: np.ndarray) -> np.ndarray:
    """np.unwrap(d, period=360, axis=0) for values already in [-180, 180)."""
    if d.shape[0] < 2:
        return d
    step = np.diff(d, axis=0)
    turns = np.round(step / 360.0)
    if not turns.any():
        return d
    d[1:] -= 360.0 * np.cumsum(turns, axis=0)
    return d


def align_angles(angles: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Shift ``angles`` (degrees) by whole turns to sit nearest ``reference``, continuously."""
    d = angles - reference
    d -= 360.0 * np.round(d / 360.0)
    return reference + np.unwrap(d, period=360.0, axis=0)


def _unwrap(degrees: np.ndarray) -> np.ndarray:
    if degrees.shape[0] < 2:
        return np.array(degrees, dtype=np.float64)
    return np.unwrap(degrees, period=360.0, axis=0)


# -- matching another clip by joint names ---------------------------------------------------------


def _joint_index(skeleton: Skeleton, other: Skeleton, strict: bool) -> np.ndarray:
    """For each joint of ``skeleton``, its index in ``other`` (−1 when absent)."""
    if other is skeleton or other.names == skeleton.names:
        return np.arange(skeleton.n_joints, dtype=np.intp)
    lookup = {name: k for k, name in enumerate(other.names)}
    index = np.array([lookup.get(n, -1) for n in skeleton.names], dtype=np.intp)
    if strict and (index < 0).any():
        missing = [n for n, k in zip(skeleton.names, index, strict=True) if k < 0]
        raise KeyError(f"the other clip has no joint named {', '.join(map(repr, missing[:5]))}")
    return index


def _other_quaternions(other: Motion, index: np.ndarray, q: np.ndarray | None = None) -> np.ndarray:
    q = local_quaternions(other) if q is None else q
    out = np.empty((other.n_frames, len(index), 4))
    out[:] = (0.0, 0.0, 0.0, 1.0)
    ok = index >= 0
    out[:, ok] = q[:, index[ok]]
    return out


def _other_translations(other: Motion, index: np.ndarray, axes: np.ndarray) -> np.ndarray:
    t = other.local_translations()
    out = np.zeros((other.n_frames, len(index)))
    ok = index >= 0
    out[:, ok] = t[:, index[ok], axes[ok]]
    return out
