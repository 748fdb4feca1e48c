"""Motion: a skeleton, a frame time and the (F, C) channel matrix in file units.

The channel matrix is the lossless truth; everything else (local and global rotations,
translations, positions) is derived from it, vectorised over frames, and cached.

Glossary: F frames, J joints, C channels; R rotation matrices (..., 3, 3); q quaternions
(..., 4) in scipy's scalar-last (x, y, z, w) order; p positions (..., 3).
"""

from __future__ import annotations

import os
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
        channels = np.array(channels, dtype=np.float64, copy=True)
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

    def _cached(self, key: str, compute) -> np.ndarray:
        value = self._cache.get(key)
        if value is None:
            value = compute()
            value.setflags(write=False)
            self._cache[key] = value
        return value

    # -- local ------------------------------------------------------------------------------

    def local_translations(self) -> np.ndarray:
        """(F, J, 3): each joint's OFFSET, with its position channels replacing it per axis."""
        return self._cached("local_t", self._local_translations)

    def _local_translations(self) -> np.ndarray:
        sk = self.skeleton
        t = np.broadcast_to(sk.offsets, (self.n_frames, sk.n_joints, 3)).copy()
        for j, columns in enumerate(sk.position_columns):
            for axis, column in columns.items():
                t[:, j, axis] = self.channels[:, column]
        return t

    def local_matrices(self) -> np.ndarray:
        """(F, J, 3, 3) local rotations from each joint's Euler channels in its own order."""
        return self._cached("local_R", self._local_matrices)

    def _local_matrices(self) -> np.ndarray:
        sk = self.skeleton
        out = np.broadcast_to(np.eye(3), (self.n_frames, sk.n_joints, 3, 3)).copy()
        for order, joints in _joints_by_order(sk).items():
            columns = np.stack([sk.rotation_columns[j] for j in joints], axis=0)  # (k, n)
            angles = self.channels[:, columns]  # (F, k, n)
            out[:, joints] = euler_to_matrices(order, angles)
        return out

    def local_quaternions(self) -> np.ndarray:
        """(F, J, 4) local rotations as scalar-last quaternions."""
        return self._cached("local_q", lambda: _matrices_to_quats(self.local_matrices()))

    # -- global (forward kinematics) ---------------------------------------------------------

    def _forward(self) -> tuple[np.ndarray, np.ndarray]:
        cached = self._cache.get("global_R")
        if cached is not None:
            return cached, self._cache["global_p"]
        R_global, p_global = forward_kinematics(
            self.skeleton, self.local_matrices(), self.local_translations()
        )
        for key, value in (("global_R", R_global), ("global_p", p_global)):
            value.setflags(write=False)
            self._cache[key] = value
        return R_global, p_global

    def global_positions(self) -> np.ndarray:
        """(F, J, 3) joint positions in file units."""
        return self._forward()[1]

    def global_matrices(self) -> np.ndarray:
        """(F, J, 3, 3) joint rotations in world space."""
        return self._forward()[0]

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
        R_global, p_global = self._forward()
        parents = np.array([s.parent for s in sites])
        offsets = np.array([s.offset for s in sites])
        return p_global[:, parents] + np.einsum("feab,eb->fea", R_global[:, parents], offsets)


def forward_kinematics(
    skeleton: Skeleton, local_R: np.ndarray, local_t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Global rotations (F, J, 3, 3) and positions (F, J, 3) from local ones.

    One batched step per depth level of the tree (not per joint): every joint at a depth
    takes its parent's global transform at once.
    """
    R_global = np.empty_like(local_R)
    p_global = np.empty_like(local_t)
    parents = skeleton.parents
    for level in skeleton.levels:
        par = parents[level]
        if par[0] < 0:  # roots: depth 0 holds only roots
            R_global[:, level] = local_R[:, level]
            p_global[:, level] = local_t[:, level]
            continue
        R_par = R_global[:, par]
        R_global[:, level] = R_par @ local_R[:, level]
        p_global[:, level] = p_global[:, par] + (R_par @ local_t[:, level, :, None])[..., 0]
    return R_global, p_global


def euler_to_matrices(order: str, degrees: np.ndarray) -> np.ndarray:
    """(..., 3, 3) matrices for intrinsic Euler angles (..., len(order)) in degrees.

    R = R_order[0] · R_order[1] · R_order[2], as BVH composes its channels. Equal to
    scipy's ``Rotation.from_euler(order.upper(), ...)`` (the tests check it) but about ten
    times faster, and this is the hot path of loading and of every slider drag.
    """
    rad = np.deg2rad(degrees)
    cos, sin = np.cos(rad), np.sin(rad)
    result = None
    for k, axis in enumerate(order):
        elementary = _elementary(axis, cos[..., k], sin[..., k])
        result = elementary if result is None else result @ elementary
    return result


def _elementary(axis: str, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    R = np.zeros((*c.shape, 3, 3))
    i = "XYZ".index(axis)
    j, k = (i + 1) % 3, (i + 2) % 3
    R[..., i, i] = 1.0
    R[..., j, j] = c
    R[..., k, k] = c
    R[..., j, k] = -s
    R[..., k, j] = s
    return R


def _joints_by_order(skeleton: Skeleton) -> dict[str, np.ndarray]:
    groups: dict[str, list[int]] = {}
    for j, order in enumerate(skeleton.rotation_orders):
        if order:
            groups.setdefault(order, []).append(j)
    return {order: np.array(joints) for order, joints in groups.items()}


def _matrices_to_quats(R: np.ndarray) -> np.ndarray:
    shape = R.shape[:-2]
    return Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat().reshape(*shape, 4)


def euler_channels(skeleton: Skeleton, rotations: Rotation | np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
    """Rotation channels for (F, J) local rotations, in each joint's own order, in degrees.

    ``rotations``: quaternions (F, J, 4) or matrices (F, J, 3, 3). The angles are unwrapped
    over frames so they stay continuous, and shifted by whole turns to sit nearest to
    ``previous`` (an (F, C) channel matrix) where one is given.

    Returns an (F, C) matrix with only the rotation columns filled (zeros elsewhere).
    """
    arr = np.asarray(rotations)
    n_frames = arr.shape[0]
    if arr.shape[-1] == 4:
        quats = arr
    else:
        quats = _matrices_to_quats(arr)
    out = np.zeros((n_frames, skeleton.n_channels))
    for order, joints in _joints_by_order(skeleton).items():
        q = quats[:, joints].reshape(-1, 4)
        if len(order) == 3:
            angles = Rotation.from_quat(q).as_euler(order, degrees=True)
        else:
            angles = _partial_euler(Rotation.from_quat(q), order)
        angles = angles.reshape(n_frames, len(joints), len(order))
        angles = np.rad2deg(np.unwrap(np.deg2rad(angles), axis=0))
        columns = np.stack([skeleton.rotation_columns[j] for j in joints], axis=0)
        if previous is not None:
            turns = np.round((previous[:, columns] - angles) / 360.0)
            # One shift per channel (the clip's median), so no new jumps appear.
            angles = angles + 360.0 * np.median(turns, axis=0)
        out[:, columns] = angles
    return out


def _partial_euler(rot: Rotation, order: str) -> np.ndarray:
    # A joint with one or two rotation channels: complete the sequence with a missing axis,
    # then drop it (its angle is ~0 for rotations the channels can express).
    missing = next(a for a in "XYZ" if a not in order)
    full = order + missing if len(order) == 2 else order + "".join(a for a in "XYZ" if a not in order)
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
    previous = template.channels if template.n_frames == np.asarray(rotations).shape[0] else None
    channels = euler_channels(sk, rotations, previous)
    if translations is None:
        if previous is None:
            raise ValueError("translations are needed when the frame count changes")
        translations = template.local_translations()
    for j, columns in enumerate(sk.position_columns):
        for axis, column in columns.items():
            channels[:, column] = translations[:, j, axis]
    return Motion(sk, template.frame_time if frame_time is None else frame_time, channels,
                  source=template.source)
