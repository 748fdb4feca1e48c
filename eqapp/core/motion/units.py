"""Guess a clip's length unit and up axis from its *motion*, not its rest skeleton.

BVH carries no unit, and rigs disagree on rest poses (upright, lying along +X, every bone
along its joint's local +Y), so the rest skeleton says little. The posed motion does:
gravity is the mean ankle → hip direction over the frames (pelvis → head without legs), any
of ±X/±Y/±Z, and the legs' length (thigh + shin, about half a person's height) tells
centimetres from metres, inches, millimetres or CMU's ~5.64 cm unit. Thresholds elsewhere
are in leg lengths (:attr:`Units.leg_length`), so a rig in m, mm or inches behaves exactly
like one in cm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .roles import find_roles, gravity_from_leaves, leg_length

#: unit name → centimetres per file unit
UNIT_SCALES = {"cm": 1.0, "m": 100.0, "mm": 0.1, "inch": 2.54, "cmu": 2.54 / 0.45}

# Standing heights (file units) that each unit makes plausible for a person.
_HEIGHT_RANGES = {
    "m": (0.5, 3.0),
    "cmu": (15.0, 45.0),
    "inch": (45.0, 100.0),
    "cm": (100.0, 300.0),
    "mm": (500.0, 3000.0),
}
_TYPICAL_HEIGHT_CM = 170.0
#: hip → knee → ankle over standing height: 0.49-0.59 on the free clips (CMU, OptiTrack, PN)
LEG_FRACTION = 0.53
_AXES = ("x", "y", "z")


@dataclass(frozen=True)
class Units:
    unit: str  # a key of UNIT_SCALES
    up_axis: str  # "x", "y" or "z": the axis gravity runs along
    scale_to_cm: float
    height: float  # standing height in file units (from the legs, else the posed extent)
    guessed: bool = True
    up_sign: int = 1  # -1 when up is the axis' negative direction
    leg_length: float = 0.0  # thigh + shin in file units; 0 for a skeleton without legs

    @property
    def up_index(self) -> int:
        return "xyz".index(self.up_axis)

    @property
    def up_vector(self) -> np.ndarray:
        return self.up_sign * np.eye(3)[self.up_index]

    @property
    def body_length(self) -> float:
        """The length thresholds are measured in: the leg length, else half the height."""
        return self.leg_length if self.leg_length > 0 else LEG_FRACTION * self.height

    def describe(self) -> str:
        how = "guessed" if self.guessed else "set"
        sign = "-" if self.up_sign < 0 else ""
        return (
            f"{self.unit} (1 unit = {self.scale_to_cm:.4g} cm), {sign}{self.up_axis.upper()}-up, "
            f"height {self.height * self.scale_to_cm:.0f} cm ({how})"
        )


def rest_points(motion) -> np.ndarray:
    """Joint and End Site positions of the rest pose, position channels averaged in."""
    sk = motion.skeleton
    offsets = np.array(sk.offsets, copy=True)
    for j, columns in enumerate(sk.position_columns):
        # a root's position is where it is, not how long it is; the joint's own channels
        # only: a long clip's (F, J, 3) translations are not built for a few means
        if motion.n_frames and columns and sk.parents[j] >= 0:
            mean = motion.joint_channels([j]).mean(axis=0)
            for axis, column in columns.items():
                offsets[j, axis] = mean[column - sk.channel_starts[j]]
    pos = np.zeros((sk.n_joints, 3))
    for j, p in enumerate(sk.parents):
        pos[j] = offsets[j] if p < 0 else pos[p] + offsets[j]
    sites = [pos[s.parent] + np.asarray(s.offset) for s in sk.end_sites]
    return np.vstack([pos, *sites]) if sites else pos


def guess_units(motion, unit: str | None = None, up_axis: str | None = None) -> Units:
    """The unit and up axis of ``motion``; pass ``unit`` or ``up_axis`` ("y", "-z", …) to
    override the guess."""
    roles = find_roles(motion)
    legs = leg_length(motion, roles.feet) if roles.feet and motion.n_frames else 0.0
    if up_axis is None:
        axis, sign = _gravity_axis(motion, roles)
    else:
        axis, sign = _parsed_axis(up_axis)
    height = legs / LEG_FRACTION if legs > 0 else _posed_height(motion, axis)
    if unit is None:
        name = _unit_for_height(height)
    else:
        name = _checked(unit.lower(), tuple(UNIT_SCALES), "unit")
    guessed = unit is None and up_axis is None
    return Units(name, _AXES[axis], UNIT_SCALES[name], height, guessed, sign, legs)


def _parsed_axis(text: str) -> tuple[int, int]:
    value = text.lower()
    sign = -1 if value.startswith("-") else 1
    axis = value[1:] if value[:1] in "+-" else value
    if axis not in _AXES:
        _checked(value, tuple(f"{s}{a}" for s in ("", "-") for a in _AXES), "up axis")
    return _AXES.index(axis), sign


def _gravity_axis(motion, roles) -> tuple[int, int]:
    """(axis, sign) of up: ankle → hip over the frames, else pelvis → head, else the two
    chain ends hanging farthest below the root, else the rest skeleton's tallest extent."""
    up: np.ndarray | None = None
    if motion.n_frames and roles.feet:
        P = motion.global_positions()
        up = np.sum([_mean_direction(P[:, f.hip] - P[:, f.ankle]) for f in roles.feet], axis=0)
    elif motion.n_frames and roles.pelvis is not None and roles.head is not None:
        P = motion.global_positions()
        up = _mean_direction(P[:, roles.head] - P[:, roles.pelvis])
    elif motion.n_frames > 1:
        down = gravity_from_leaves(motion.skeleton, motion)
        up = None if down is None else -down
    if up is None or np.linalg.norm(up) < 1e-9:
        extent = np.ptp(rest_points(motion), axis=0)
        return (1 if extent[1] >= extent[2] else 2), 1
    axis = int(np.argmax(np.abs(up)))
    return axis, (1 if up[axis] > 0 else -1)


def _mean_direction(v: np.ndarray) -> np.ndarray:
    """Mean of the unit vectors (F, 3) → (3,)."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return (v / np.maximum(n, 1e-12)).mean(axis=0)


def _posed_height(motion, axis: int) -> float:
    """The figure's extent along up in a typical (median) frame, End Sites included."""
    if not motion.n_frames:
        return float(np.ptp(rest_points(motion)[:, axis]))
    points = np.concatenate([motion.global_positions(), motion.end_site_positions()], axis=1)
    return float(np.median(np.ptp(points[..., axis], axis=1)))


def _unit_for_height(height: float) -> str:
    for name, (low, high) in _HEIGHT_RANGES.items():
        if low <= height < high:
            return name
    if height <= 0:
        return "cm"
    # Outside every range: the unit that makes the figure closest to a typical person.
    return min(UNIT_SCALES, key=lambda n: abs(np.log(height * UNIT_SCALES[n] / _TYPICAL_HEIGHT_CM)))


def _checked(value: str, allowed: tuple[str, ...], what: str) -> str:
    if value not in allowed:
        raise ValueError(f"unknown {what} {value!r}; expected one of {', '.join(allowed)}")
    return value


def unit_warnings(motion, units: Units) -> list[str]:
    """Things about the clip's placement an animator should know."""
    out = []
    low, high = _HEIGHT_RANGES[units.unit]
    if not low <= units.height < high:
        out.append(
            f"height {units.height:.3g} units is unusual for a person; unit guessed as {units.unit}"
        )
    pos = units.up_sign * motion.global_positions()[..., units.up_index]
    lowest = np.percentile(pos.min(axis=1), 5)
    if lowest < -0.25 * units.height:
        out.append(
            f"the skeleton sits {-lowest * units.scale_to_cm:.0f} cm below the ground "
            f"(height 0) for most of the clip; its root position may be offset"
        )
    return out
