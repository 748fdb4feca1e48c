"""Motion: a skeleton, a frame time and the (F, C) channel matrix in file units.

The channel matrix is the lossless truth; everything else (local and global rotations,
translations, positions) is derived from it, vectorised over frames, and cached.

Glossary: F frames, J joints, C channels; R rotation matrices (..., 3, 3); q quaternions
(..., 4) in scipy's scalar-last (x, y, z, w) order; p positions (..., 3).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from .skeleton import Skeleton


class Motion:
    """An immutable clip. Derived arrays are computed on first use and cached."""

    def __init__(
        self,
        skeleton: Skeleton,
        frame_time: float,
        channels: np.ndarray,
        warnings: Sequence[str] = (),
        source: str | os.PathLike | None = None,
    ):
        self._take(
            skeleton, frame_time, np.array(channels, dtype=np.float64, copy=True), warnings, source
        )

    def _take(self, skeleton, frame_time, channels, warnings, source) -> None:
        if channels.ndim != 2 or channels.shape[1] != skeleton.n_channels:
            raise ValueError(
                f"channels must be (frames, {skeleton.n_channels}); got {channels.shape}"
            )
        if not frame_time > 0:
            raise ValueError(f"frame_time must be positive, got {frame_time}")
        channels.setflags(write=False)
        self.skeleton = skeleton
        self.frame_time = float(frame_time)
        self.channels = channels
        self.warnings = tuple(warnings)
        self.source = None if source is None else str(source)
        self._cache: dict[str, np.ndarray] = {}

    def __repr__(self) -> str:
        return (
            f"Motion({self.skeleton.n_joints} joints, {self.n_frames} frames at "
            f"{self.fps:.4g} fps, {self.skeleton.n_channels} channels)"
        )

    @property
    def n_frames(self) -> int:
        return self.channels.shape[0]

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    @property
    def duration(self) -> float:
        return self.n_frames * self.frame_time

    def with_channels(self, channels: np.ndarray, frame_time: float | None = None) -> Motion:
        """A new clip on the same skeleton."""
        return Motion(
            self.skeleton,
            self.frame_time if frame_time is None else frame_time,
            channels,
            source=self.source,
        )

    @classmethod
    def _owning(cls, skeleton, frame_time, channels, warnings=(), source=None) -> Motion:
        """A clip that takes ``channels`` (a fresh float64 array nobody else holds) uncopied."""
        self = cls.__new__(cls)
        self._take(skeleton, frame_time, channels, warnings, source)
        return self

    def _cached(self, key: str, compute) -> np.ndarray:
        value = self._cache.get(key)
        if value is None:
            value = compute()
            value.setflags(write=False)
            self._cache[key] = value
        return value

    # Internally the arrays are kept "component-major", frames last: rotations (3, 3, J, F),
    # translations and positions (3, J, F). Every step of the maths is then an elementwise
    # operation on long contiguous rows instead of a batched product of tiny 3×3 matrices.
    # The public methods return the documented (F, J, ...) layout.

    # -- local ------------------------------------------------------------------------------

    def local_translations(self) -> np.ndarray:
        """(F, J, 3): each joint's OFFSET, with its position channels replacing it per axis."""
        return self._cached("local_t", lambda: _frames_first(self._local_t_fl()))

    def _local_t_fl(self) -> np.ndarray:
        return self._cached("local_t_fl", self._compute_local_t_fl)

    def _compute_local_t_fl(self) -> np.ndarray:
        sk = self.skeleton
        t = np.empty((3, sk.n_joints, self.n_frames))
        t[...] = sk.offsets.T[:, :, None]
        for j, columns in enumerate(sk.position_columns):
            for axis, column in columns.items():
                t[axis, j] = self.channels[:, column]
        return t

    def local_matrices(self) -> np.ndarray:
        """(F, J, 3, 3) local rotations from each joint's Euler channels in its own order."""
        return self._cached("local_R", lambda: _frames_first(self._local_R_fl()))

    def _local_R_fl(self) -> np.ndarray:
        return self._cached("local_R_fl", self._compute_local_R_fl)

    def _compute_local_R_fl(self) -> np.ndarray:
        sk = self.skeleton
        n_frames = self.n_frames
        out = np.zeros((3, 3, sk.n_joints, n_frames))
        for a in range(3):
            out[a, a] = 1.0
        channels_t = None
        for order, joints in _joints_by_order(sk).items():
            if channels_t is None:
                channels_t = np.ascontiguousarray(self.channels.T)  # (C, F)
            columns = np.stack([sk.rotation_columns[j] for j in joints], axis=1)  # (n, k)
            angles = channels_t[columns]  # (n, k, F)
            entries = _euler_entries(order, angles)
            rows = _as_index(joints)
            for a in range(3):
                for b in range(3):
                    out[a, b, rows] = entries[a][b]
        return out

    def local_quaternions(self) -> np.ndarray:
        """(F, J, 4) local rotations as scalar-last quaternions."""
        return self._cached("local_q", lambda: _matrices_to_quats(self.local_matrices()))

    # -- global (forward kinematics) ---------------------------------------------------------

    def _forward_fl(self) -> tuple[np.ndarray, np.ndarray]:
        cached = self._cache.get("global_R_fl")
        if cached is not None:
            return cached, self._cache["global_p_fl"]
        R_global, p_global = _forward_kinematics_fl(
            self.skeleton, self._local_R_fl(), self._local_t_fl()
        )
        for key, value in (("global_R_fl", R_global), ("global_p_fl", p_global)):
            value.setflags(write=False)
            self._cache[key] = value
        return R_global, p_global

    def _forward(self) -> tuple[np.ndarray, np.ndarray]:
        return self.global_matrices(), self.global_positions()

    def global_positions(self) -> np.ndarray:
        """(F, J, 3) joint positions in file units."""
        return self._cached("global_p", lambda: _frames_first(self._forward_fl()[1], copy=True))

    def global_matrices(self) -> np.ndarray:
        """(F, J, 3, 3) joint rotations in world space."""
        return self._cached("global_R", lambda: _frames_first(self._forward_fl()[0], copy=True))

    def global_quaternions(self) -> np.ndarray:
        """(F, J, 4) joint rotations in world space, scalar-last."""
        return self._cached("global_q", lambda: _matrices_to_quats(self.global_matrices()))

    def end_site_positions(self) -> np.ndarray:
        """(F, E, 3) positions of the End Sites in file order."""
        return self._cached("end_sites", self._end_site_positions)

    def _end_site_positions(self) -> np.ndarray:
        sites = self.skeleton.end_sites
        if not sites:
            return np.zeros((self.n_frames, 0, 3))
        R_global, p_global = self._forward_fl()
        parents = np.array([s.parent for s in sites])
        offsets = np.array([s.offset for s in sites])  # (E, 3)
        # (3, E, F): p + R · offset
        out = p_global[:, parents] + np.einsum("abef,eb->aef", R_global[:, :, parents], offsets)
        return _frames_first(out, copy=True)


def _frames_first(array: np.ndarray, copy: bool = False) -> np.ndarray:
    """(3, J, F) → (F, J, 3) and (3, 3, J, F) → (F, J, 3, 3); a view unless ``copy``."""
    view = array.transpose(2, 1, 0) if array.ndim == 3 else array.transpose(3, 2, 0, 1)
    return np.ascontiguousarray(view) if copy else view


def _components_first(array: np.ndarray) -> np.ndarray:
    """(F, J, 3) → (3, J, F) and (F, J, 3, 3) → (3, 3, J, F), contiguous."""
    if array.ndim == 3:
        return np.ascontiguousarray(array.transpose(2, 1, 0))
    return np.ascontiguousarray(array.transpose(2, 3, 1, 0))


def _as_index(joints: np.ndarray):
    """A slice when the joints are consecutive (a view, not a gather), else the array."""
    if joints.size and np.all(np.diff(joints) == 1):
        return slice(int(joints[0]), int(joints[-1]) + 1)
    return joints


def forward_kinematics(
    skeleton: Skeleton, local_R: np.ndarray, local_t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Global rotations (F, J, 3, 3) and positions (F, J, 3) from local ones.

    ``local_R`` (F, J, 3, 3) rotations and ``local_t`` (F, J, 3) translations (the OFFSET, or
    the position channels where the joint has them). Loops over the joints in file order
    (parents first), vectorised over frames.
    """
    local_R = np.asarray(local_R, dtype=np.float64)
    local_t = np.asarray(local_t, dtype=np.float64)
    R_global, p_global = _forward_kinematics_fl(
        skeleton, _components_first(local_R), _components_first(local_t)
    )
    return _frames_first(R_global, copy=True), _frames_first(p_global, copy=True)


def _forward_kinematics_fl(
    skeleton: Skeleton, local_R: np.ndarray, local_t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Forward kinematics on component-major arrays: (3, 3, J, F) and (3, J, F).

    Each joint's 3×3 product is written out as nine sums of three row products, so numpy
    works on rows of F values at a time.
    """
    R_global = np.empty_like(local_R)
    p_global = np.empty_like(local_t)
    tmp = np.empty(local_R.shape[-1])
    for j, p in enumerate(skeleton.parents):
        if p < 0:
            R_global[:, :, j] = local_R[:, :, j]
            p_global[:, j] = local_t[:, j]
            continue
        A = R_global[:, :, p]
        B = local_R[:, :, j]
        t = local_t[:, j]
        for a in range(3):
            a0, a1, a2 = A[a, 0], A[a, 1], A[a, 2]
            for b in range(3):
                out = R_global[a, b, j]
                np.multiply(a0, B[0, b], out=out)
                np.multiply(a1, B[1, b], out=tmp)
                out += tmp
                np.multiply(a2, B[2, b], out=tmp)
                out += tmp
            out = p_global[a, j]
            np.multiply(a0, t[0], out=out)
            np.multiply(a1, t[1], out=tmp)
            out += tmp
            np.multiply(a2, t[2], out=tmp)
            out += tmp
            out += p_global[a, p]
    return R_global, p_global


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
    result = None
    for k, axis in enumerate(order):
        elementary = _elementary(axis, cos[k], sin[k])
        result = elementary if result is None else _product(result, elementary)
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


def _joints_by_order(skeleton: Skeleton) -> dict[str, np.ndarray]:
    groups: dict[str, list[int]] = {}
    for j, order in enumerate(skeleton.rotation_orders):
        if order:
            groups.setdefault(order, []).append(j)
    return {order: np.array(joints) for order, joints in groups.items()}


def _matrices_to_quats(R: np.ndarray) -> np.ndarray:
    shape = R.shape[:-2]
    return Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat().reshape(*shape, 4)


def euler_channels(
    skeleton: Skeleton, rotations: Rotation | np.ndarray, previous: np.ndarray | None = None
) -> np.ndarray:
    """Rotation channels for (F, J) local rotations, in each joint's own order, in degrees.

    ``rotations``: quaternions (F, J, 4) or matrices (F, J, 3, 3). The angles are unwrapped
    over frames so they stay continuous or, where ``previous`` (an (F, C) channel matrix) is
    given, shifted frame by frame by whole turns to sit nearest to it.

    Returns an (F, C) matrix with only the rotation columns filled (zeros elsewhere).
    """
    quats = _local_quaternions(skeleton, rotations)
    n_frames = quats.shape[0]
    out = np.zeros((n_frames, skeleton.n_channels))
    for order, joints in _joints_by_order(skeleton).items():
        q = quats[:, joints].reshape(-1, 4)
        with warnings.catch_warnings():
            # At gimbal lock scipy picks one of the equivalent angle sets, which is all
            # a channel matrix can hold; the warning would only alarm the user.
            warnings.filterwarnings("ignore", message=".*[Gg]imbal lock", category=UserWarning)
            if len(order) == 3:
                angles = Rotation.from_quat(q).as_euler(order, degrees=True)
            else:
                angles = _partial_euler(Rotation.from_quat(q), order)
        angles = angles.reshape(n_frames, len(joints), len(order))
        columns = np.stack([skeleton.rotation_columns[j] for j in joints], axis=0)
        if previous is None:
            angles = np.rad2deg(np.unwrap(np.deg2rad(angles), axis=0))
        else:
            # Frame by frame, the whole turn nearest the template's angle: an unchanged
            # rotation gives the template's channel back exactly (wraps included), and an
            # edit never differs from the input by a spurious 360°.
            angles = angles + 360.0 * np.round((previous[:, columns] - angles) / 360.0)
        out[:, columns] = angles
    return out


def _local_quaternions(skeleton: Skeleton, rotations) -> np.ndarray:
    """(F, J, 4) quaternions from quaternions, matrices or a scipy Rotation."""
    if isinstance(rotations, Rotation):
        arr = rotations.as_quat().reshape(-1, skeleton.n_joints, 4)
    else:
        arr = np.asarray(rotations, dtype=np.float64)
    if arr.ndim < 3 or arr.shape[1] != skeleton.n_joints or arr.shape[2:] not in ((4,), (3, 3)):
        raise ValueError(
            f"rotations must be (frames, {skeleton.n_joints}, 4) quaternions or "
            f"(frames, {skeleton.n_joints}, 3, 3) matrices; got {arr.shape}"
        )
    return arr if arr.shape[2:] == (4,) else _matrices_to_quats(arr)


def _partial_euler(rot: Rotation, order: str) -> np.ndarray:
    # A joint with one or two rotation channels: complete the sequence with a missing axis,
    # then drop it (its angle is ~0 for rotations the channels can express).
    missing = next(a for a in "XYZ" if a not in order)
    full = (
        order + missing if len(order) == 2 else order + "".join(a for a in "XYZ" if a not in order)
    )
    angles = rot.as_euler(full, degrees=True)
    return angles[:, : len(order)]


def motion_from_local(
    template: Motion,
    rotations: np.ndarray,
    translations: np.ndarray | None = None,
    frame_time: float | None = None,
) -> Motion:
    """Build a clip on ``template``'s skeleton from local rotations and translations.

    ``rotations``: (F, J, 4) quaternions or (F, J, 3, 3) matrices. ``translations``: (F, J, 3);
    only the axes that have position channels are written. Angles stay nearest the template's
    channels when the frame counts match, so the output has no 360° jumps against the input.
    """
    sk = template.skeleton
    quats = _local_quaternions(sk, rotations)
    previous = template.channels if template.n_frames == quats.shape[0] else None
    channels = euler_channels(sk, quats, previous)
    if translations is None:
        if previous is None:
            raise ValueError("translations are needed when the frame count changes")
        translations = template.local_translations()
    for j, columns in enumerate(sk.position_columns):
        for axis, column in columns.items():
            channels[:, column] = translations[:, j, axis]
    return Motion(
        sk,
        template.frame_time if frame_time is None else frame_time,
        channels,
        source=template.source,
    )
