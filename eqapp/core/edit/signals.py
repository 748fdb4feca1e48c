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
- Translations: the body root's horizontal axes (the pelvis's under a still helper root, see
  :func:`body_root`) keep a least-squares line aside (the travel), so a clip's ends do not
  ring; every other position channel (the root's height too) keeps its mean.

The inverse writes BVH Euler channels that follow the template clip's convention: per frame the
Euler solution (of the two, and whole turns) nearest the reference channels, then made
continuous, so with every gain 1 the channels come back as they were, wraps and all.
"""

from __future__ import annotations

import copy

import numpy as np
from scipy.spatial.transform import Rotation

from ..motion.motion import Motion, euler_channels, motion_from_local
from ..motion.roles import find_roles
from ..motion.rotations import (
    align_angles,
    compose_exp,
    continuous_log,
    euler_to_quaternions,
    mean_quaternions,
    unwrap_degrees,
)
from ..motion.skeleton import Skeleton
from ..motion.units import guess_units

ROTATION_MODES = ("rotvec", "euler")
#: Joints per step of the log map (its temporaries stay small on a long clip).
_JOINT_CHUNK = 8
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
        self.up_axis = up_axis.lower()
        self.up_index = "xyz".index(self.up_axis)
        self._own_q: np.ndarray | None = None  # the clip's quaternions while building
        self._layout()
        self._reference_quantities()
        signals = self.signals_of(motion)
        signals.setflags(write=False)
        self._signals: np.ndarray | None = signals
        self._own_q = None
        self.joint_names = sk.names

    @property
    def signals(self) -> np.ndarray:
        """(F, n) the clip's own signals (read-only; computed again after
        :meth:`forget_signals`)."""
        if self._signals is None:
            signals = self.signals_of(self.motion)
            signals.setflags(write=False)
            self._signals = signals
        return self._signals

    @signals.setter
    def signals(self, value: np.ndarray) -> None:
        self._signals = value

    def forget_signals(self) -> None:
        """Let the signals go (1x the channels) for an owner that has what it needs of them
        (a long clip's equalizer: its bands' spectra give them back); asked for again, they
        are computed from the clip."""
        self._signals = None

    # -- layout -----------------------------------------------------------------------------

    def _layout(self) -> None:
        sk = self.skeleton
        columns: list[np.ndarray] = []
        labels: list[list[str]] = []
        col_joint: list[int] = []
        rot_cols: list[list[int]] = []
        rot_joints: list[int] = []
        euler_cols: list[int] = []
        euler_chan: list[int] = []
        t_cols: list[int] = []
        t_joint: list[int] = []
        t_axis: list[int] = []
        t_chan: list[int] = []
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
        # The body's travel is its root's, the pelvis under a still helper root (RL_BoneRoot,
        # Reference): there a gain on the hips scaled the whole walk's length.
        body = body_root(self.motion)
        roots = self._t_joint == body
        self.translation_columns = self._t_cols
        #: signal columns of the body root's translation (the ones ``root_gains`` act on)
        self.root_translation_columns = self._t_cols[roots]
        self._travel = roots & (self._t_axis != _local_up(self.motion, body, self.up_index))

    def _reference_quantities(self, rotations: bool = True) -> None:
        m = self.motion
        frames = np.arange(m.n_frames, dtype=np.float64)
        if not rotations:
            pass
        elif self.rotations == "rotvec" and len(self._rot_joints):
            # reused by signals_of(m) just after, then let go (not kept by the clip: 1.3x)
            own_q = self._own_q = m.local_quaternions(keep=False)
            q = own_q[:, self._rot_joints]
            self._mean_q = mean_quaternions(q)
            self._mean_R = Rotation.from_quat(self._mean_q).as_matrix()
        elif self.rotations == "euler" and len(self._euler_cols):
            self._euler_mean = unwrap_degrees(m.channels[:, self._euler_chan]).mean(axis=0)
        x = m.channels[:, self._t_chan]
        line = np.zeros((2, len(self._t_cols)))
        if m.n_frames:
            line[0] = x.mean(axis=0)
        if m.n_frames > 1 and self._travel.any():
            slope, icept = np.polyfit(frames, x[:, self._travel], 1)
            line[0, self._travel] = icept
            line[1, self._travel] = slope
        self._t_line = line

    # -- a clip that differs on a few joints --------------------------------------------------

    def rereferenced(self, motion: Motion, joints) -> SignalMap:
        """The map of ``motion``, a clip like this map's (same skeleton and frames) but for the
        channels of ``joints`` (indices): only their means and columns are computed again (and
        the translations' lines, a few columns), the rest is shared. Equals SignalMap(motion)
        (rotvec; the up axis kept)."""
        if self.rotations != "rotvec":
            raise ValueError("only a rotvec signal map is derived for a few joints")
        if motion.skeleton.names != self.skeleton.names or motion.n_frames != self.motion.n_frames:
            raise ValueError("the clip must have this map's joints and frames")
        new = copy.copy(self)
        new.motion = motion
        k = np.flatnonzero(np.isin(self._rot_joints, np.asarray(list(joints), dtype=np.intp)))
        q = _joint_quaternions(motion, self._rot_joints[k])
        new._mean_q, new._mean_R = np.array(self._mean_q), np.array(self._mean_R)
        new._mean_q[k] = mean_quaternions(q)
        new._mean_R[k] = Rotation.from_quat(new._mean_q[k]).as_matrix()
        new._reference_quantities(rotations=False)
        S = np.array(self.signals)
        S[:, self._rot_cols[k]] = continuous_log(q, new._mean_q[k])
        S[:, self._t_cols] = motion.channels[:, self._t_chan] - new._trend(motion.n_frames)
        S.setflags(write=False)
        new.signals = S
        return new

    def columns(self, joints) -> np.ndarray:
        """The signal columns of ``joints`` (indices), in order."""
        picked = [self.joint_columns[j] for j in sorted(set(joints))]
        return np.concatenate(picked) if picked else np.zeros(0, dtype=np.intp)

    def joint_signals(self, other: Motion, joints, root=None) -> np.ndarray:
        """(F_other, c) the :meth:`columns` of ``joints`` of :meth:`signals_of` ``other``
        (strict=False), computed for those joints only (rotvec; ``other``'s quaternions
        are computed once and kept by it, for a clip mixed again and again). ``root``: (j,
        L (F, 3, 3), T (F, 3)) a joint of ``other`` whose local transform is taken from these
        instead (:func:`turned_root`'s, a clip turned at its root)."""
        index = _joint_index(self.skeleton, other.skeleton, False)
        out = np.zeros((other.n_frames, self.n_signals))
        k = np.flatnonzero(np.isin(self._rot_joints, np.asarray(list(joints), dtype=np.intp)))
        theirs = index[self._rot_joints[k]]
        q = np.zeros((other.n_frames, len(k), 4))
        q[..., 3] = 1.0
        q[:, theirs >= 0] = other.local_quaternions()[:, theirs[theirs >= 0]]  # kept by other
        if root is not None and (theirs == root[0]).any():
            q[:, theirs == root[0]] = Rotation.from_matrix(root[1]).as_quat()[:, None]
        out[:, self._rot_cols[k]] = continuous_log(q, self._mean_q[k])
        picked = np.isin(self._t_joint, np.asarray(list(joints), dtype=np.intp))
        t = _other_translations(other, index[self._t_joint[picked]], self._t_axis[picked])
        if root is not None:
            mine = index[self._t_joint[picked]] == root[0]
            t[:, mine] = root[2][:, self._t_axis[picked][mine]]
        trend = self._trend(other.n_frames)[:, picked]
        out[:, self._t_cols[picked]] = t - trend
        return out[:, self.columns(joints)]

    # -- forward ----------------------------------------------------------------------------

    def signals_of(self, other: Motion, strict: bool = True) -> np.ndarray:
        """(F_other, n) signals of ``other`` in this map's frame, matching joints by name.

        ``strict=False`` leaves the columns of joints ``other`` lacks at zero (no motion).
        """
        index = _joint_index(self.skeleton, other.skeleton, strict)
        n_frames = other.n_frames
        out = np.zeros((n_frames, self.n_signals))
        if self.rotations == "rotvec" and len(self._rot_joints):
            own = self._own_q if other is self.motion else None
            # another clip keeps its quaternions (mixed again and again); this map's own
            # clip not: they are 1.3x its channels, and needed again only after
            # forget_signals
            q = other.local_quaternions(keep=other is not self.motion) if own is None else own
            joints = index[self._rot_joints]
            # a few joints at a time: the log's temporaries over every joint were 6x the
            # channels (per joint the same values)
            for start in range(0, len(joints), _JOINT_CHUNK):
                k = slice(start, start + _JOINT_CHUNK)
                qk = _other_quaternions(q, joints[k])
                out[:, self._rot_cols[k]] = continuous_log(qk, self._mean_q[k])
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
        x = unwrap_degrees(other.channels[:, chans])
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
            R[:, self._rot_joints] = compose_exp(self._mean_R, S[:, self._rot_cols])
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
            channels = euler_channels(self.skeleton, R, reference_channels)
        channels[:, self._t_chan] = t[:, self._t_joint, self._t_axis]
        return Motion.from_arrays(
            self.skeleton,
            frame_time,
            channels,
            copy=False,
            source=m.source,
            local_rotations_fl=None if R is None else R.transpose(2, 3, 1, 0),
            local_translations_fl=t.transpose(2, 1, 0),
        )


def build_motion(
    template: Motion,
    R: np.ndarray,
    t: np.ndarray,
    reference_channels: np.ndarray | None,
    frame_time: float,
) -> Motion:
    """A clip on ``template``'s skeleton from local rotations (F, J, 3, 3) and translations
    (F, J, 3), which it keeps (read-only) as its own."""
    sk = template.skeleton
    channels = euler_channels(sk, R, reference_channels)
    for j, columns in enumerate(sk.position_columns):
        for axis, column in columns.items():
            channels[:, column] = t[:, j, axis]
    return Motion.from_arrays(
        sk,
        frame_time,
        channels,
        copy=False,
        source=template.source,
        local_rotations_fl=R.transpose(2, 3, 1, 0),
        local_translations_fl=t.transpose(2, 1, 0),
    )


def _euler_motion(smap: SignalMap, S: np.ndarray) -> Motion:
    channels = np.zeros((S.shape[0], smap.skeleton.n_channels))
    channels[:, smap._euler_chan] = smap._euler_mean + S[:, smap._euler_cols]
    return Motion(smap.skeleton, smap.motion.frame_time, channels)


# -- turning another clip to this one's heading ----------------------------------------------------


def body_root(motion: Motion) -> int:
    """The joint whose world transform carries the body's heading and travel: the pelvis when
    it has position channels of its own (a still helper root above it — RL_BoneRoot,
    Reference, an armature root — carries neither), else the skeleton's root."""
    pelvis = find_roles(motion).pelvis
    if pelvis is not None and motion.skeleton.position_columns[pelvis]:
        return int(pelvis)
    return 0


def _local_up(motion: Motion, joint: int, up: int) -> int:
    """The axis of ``joint``'s translation channels (its parent's frame) nearest the world's
    ``up``: a still Z-up armature root above a Y-up body leaves the body's height on Y."""
    parent = motion.skeleton.parents[joint]
    if parent < 0 or motion.n_frames == 0:
        return up
    R = motion.global_matrices()[0, parent]  # world from the parent's frame
    return int(np.argmax(np.abs(R[up])))


def heading(motion: Motion, up: int, axis: int, joint: int = 0) -> np.ndarray:
    """(F,) radians: ``joint``'s yaw about ``up``, the angle of its local ``axis`` (0, 1 or 2)
    in the horizontal plane (from the lower to the higher horizontal axis)."""
    a, b = (k for k in range(3) if k != up)
    v = motion.world_fl()[0][:, axis, joint]  # (3, F) the joint's axis in the world
    return np.arctan2(v[b], v[a])


def facing_axis(motion: Motion, up: int, joint: int = 0) -> int:
    """``joint``'s local axis that lies most level over the clip (its heading reads best)."""
    R = motion.world_fl()[0][up, :, joint]  # (3, F) the up row of its world rotation
    return int(np.argmin(np.abs(R).mean(axis=1)))


def align_heading(reference: Motion, other: Motion, up_axis: str | None = None) -> Motion:
    """``other`` turned about the up axis to ``reference``'s heading and moved so its body
    starts where the reference's does (horizontally), frame for frame; the pose unchanged.

    Heading: the yaw of the body's root (:func:`body_root`, the pelvis under any still helper
    root; :func:`heading`), its difference to the reference's averaged on the circle over
    the frames the clips share (put them in phase first). The turn is applied at that joint,
    as a turn of the world about the up axis (whatever its parents hold). The up axis is
    eqapp.core.motion.units' guess for ``reference`` unless given.
    """
    if other.n_frames == 0 or reference.n_frames == 0:
        return other
    up_axis = up_axis or guess_units(reference).up_axis
    return turned(other, heading_turn(reference, other, up_axis), up_axis)


def heading_turn(reference: Motion, other: Motion, up_axis: str) -> tuple[int, float, np.ndarray]:
    """What :func:`align_heading` turns and moves ``other`` by: the joint it turns at (the
    body root), the angle (radians) about the up axis and the (3,) horizontal shift after
    the turn (what a cache compares)."""
    up = "xyz".index(up_axis.lower())
    j_ref = body_root(reference)
    j = _body_root_of(reference, other)
    axis = facing_axis(reference, up, j_ref)
    n = min(reference.n_frames, other.n_frames)
    turn = heading(reference, up, axis, j_ref)[:n] - heading(other, up, axis, j)[:n]
    angle = float(np.arctan2(np.sin(turn).mean(), np.cos(turn).mean()))
    world = _turned_root(other, j, _turn_matrix(angle, up))[2]
    shift = reference.world_fl()[1][:, j_ref, 0] - world[0]
    shift[up] = 0.0
    return j, angle, shift


def turned(other: Motion, turn: tuple[int, float, np.ndarray], up_axis: str) -> Motion:
    """``other`` turned about the up axis at joint ``j`` by ``angle`` and moved by ``shift``
    (``turn`` = (j, angle, shift), :func:`heading_turn`'s); the pose unchanged."""
    up = "xyz".index(up_axis.lower())
    j, angle, shift = turn
    L, T = np.array(other.local_matrices()), np.array(other.local_translations())
    L[:, j], T[:, j] = turned_root(other, j, angle, shift, up)
    return motion_from_local(other, L, T)


def turned_root(
    other: Motion, j: int, angle: float, shift: np.ndarray, up: int
) -> tuple[np.ndarray, np.ndarray]:
    """Joint ``j``'s local rotations (F, 3, 3) and translations (F, 3) in :func:`turned`'s
    clip (the only joint it changes)."""
    Pr, Pp, world, Lj = _turned_root(other, j, _turn_matrix(angle, up))
    return Lj, np.einsum("...ji,...j->...i", Pr, world + shift - Pp)


def _turn_matrix(angle: float, up: int) -> np.ndarray:
    a, b = (k for k in range(3) if k != up)
    Q = np.eye(3)
    Q[a, a], Q[a, b], Q[b, a], Q[b, b] = np.cos(angle), -np.sin(angle), np.sin(angle), np.cos(angle)
    return Q


def _turned_root(other: Motion, j: int, Q: np.ndarray):
    """Joint ``j``'s parents' world transform (F, 3, 3), (F, 3), its world position turned by
    ``Q`` (F, 3) and its local rotation turned (F, 3, 3)."""
    parent = other.skeleton.parents[j]
    if parent < 0:
        Pr, Pp = np.eye(3), np.zeros(3)
    else:  # the parents' world transform, per frame (F, 3, 3) and (F, 3)
        Pr, Pp = other.global_matrices()[:, parent], other.global_positions()[:, parent]
    # world = Pr·t + Pp turned by Q; the local rotation turned by Prᵀ·Q·Pr
    Lj = np.swapaxes(Pr, -1, -2) @ Q @ Pr @ other.local_matrices()[:, j]
    world = np.einsum("...ij,...j->...i", Pr, other.local_translations()[:, j]) + Pp
    return Pr, Pp, world @ Q.T, Lj


def _body_root_of(reference: Motion, other: Motion) -> int:
    """``other``'s joint matching ``reference``'s body root (by name, else its own)."""
    name = reference.skeleton.names[body_root(reference)]
    return other.skeleton.names.index(name) if name in other.skeleton.names else body_root(other)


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


def _joint_quaternions(motion: Motion, joints: np.ndarray) -> np.ndarray:
    """(F, k, 4) local quaternions of ``joints`` (k indices), as Motion.local_quaternions
    computes them (from the channels, scalar part made non-negative)."""
    sk = motion.skeleton
    out = np.zeros((motion.n_frames, len(joints), 4))
    out[..., 3] = 1.0
    for i, j in enumerate(joints):
        if sk.rotation_orders[j]:
            angles = motion.channels[:, sk.rotation_columns[j]]
            out[:, i] = euler_to_quaternions(sk.rotation_orders[j], angles)
    out *= np.where(out[..., 3:] < 0, -1.0, 1.0)
    return out


def _other_quaternions(q: np.ndarray, index: np.ndarray) -> np.ndarray:
    """(F, k, 4) the quaternions (F, J, 4) of joints ``index`` (identity where −1)."""
    out = np.empty((q.shape[0], len(index), 4))
    out[:] = (0.0, 0.0, 0.0, 1.0)
    ok = index >= 0
    out[:, ok] = q[:, index[ok]]
    return out


def _other_translations(other: Motion, index: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """(F, k) local translation ``axes[i]`` of joint ``index[i]`` of ``other`` (0 where the
    index is −1), from its pieces: no (F, J, 3) array of constant OFFSETs is built."""
    t = other.joint_pieces("local_translations_fl")
    out = np.zeros((other.n_frames, len(index)))
    for i, (j, axis) in enumerate(zip(index, axes, strict=True)):
        if j >= 0:
            out[:, i] = t[j][axis]
    return out
