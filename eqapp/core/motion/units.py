"""Guess a clip's length unit and up axis from its rest skeleton.

BVH carries no unit. A standing human is 1.5–2 m tall, so the rest skeleton's height in
file units tells centimetres from metres, inches, millimetres or CMU's ~5.64 cm unit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: unit name → centimetres per file unit
UNIT_SCALES = {"cm": 1.0, "m": 100.0, "mm": 0.1, "inch": 2.54, "cmu": 2.54 / 0.45}

# Rest heights (file units) that each unit makes plausible for a person.
_HEIGHT_RANGES = {
    "m": (0.5, 3.0),
    "cmu": (15.0, 45.0),
    "inch": (45.0, 100.0),
    "cm": (100.0, 300.0),
    "mm": (500.0, 3000.0),
}
_TYPICAL_HEIGHT_CM = 170.0


@dataclass(frozen=True)
class Units:
    unit: str  # a key of UNIT_SCALES
    up_axis: str  # "y" or "z"
    scale_to_cm: float
    height: float  # rest height in file units
    guessed: bool = True

    @property
    def up_index(self) -> int:
        return "xyz".index(self.up_axis)

    def describe(self) -> str:
        how = "guessed" if self.guessed else "set"
        return (
            f"{self.unit} (1 unit = {self.scale_to_cm:.4g} cm), {self.up_axis.upper()}-up, "
            f"rest height {self.height * self.scale_to_cm:.0f} cm ({how})"
        )


def rest_points(motion) -> np.ndarray:
    """Joint and End Site positions of the rest pose, position channels averaged in."""
    sk = motion.skeleton
    offsets = np.array(sk.offsets, copy=True)
    if motion.n_frames:
        mean_t = motion.local_translations().mean(axis=0)
        for j, columns in enumerate(sk.position_columns):
            if sk.parents[j] >= 0:  # a root's position is where it is, not how long it is
                for axis in columns:
                    offsets[j, axis] = mean_t[j, axis]
    pos = np.zeros((sk.n_joints, 3))
    for j, p in enumerate(sk.parents):
        pos[j] = offsets[j] if p < 0 else pos[p] + offsets[j]
    sites = [pos[s.parent] + np.asarray(s.offset) for s in sk.end_sites]
    return np.vstack([pos, *sites]) if sites else pos


def guess_units(motion, unit: str | None = None, up_axis: str | None = None) -> Units:
    """The unit and up axis of ``motion``; pass ``unit`` or ``up_axis`` to override the guess."""
    points = rest_points(motion)
    extent = points.max(axis=0) - points.min(axis=0)
    if up_axis is None:
        # A T-pose spreads the arms along X, so only Y and Z compete for "up".
        up = "y" if extent[1] >= extent[2] else "z"
    else:
        up = _checked(up_axis.lower(), ("y", "z"), "up axis")
    height = float(extent["xyz".index(up)])
    if unit is None:
        name = _unit_for_height(height)
    else:
        name = _checked(unit.lower(), tuple(UNIT_SCALES), "unit")
    return Units(name, up, UNIT_SCALES[name], height, guessed=unit is None and up_axis is None)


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
            f"rest height {units.height:.3g} units is unusual for a person; "
            f"unit guessed as {units.unit}"
        )
    pos = motion.global_positions()[..., units.up_index]
    lowest = np.percentile(pos.min(axis=1), 5)
    if lowest < -0.25 * units.height:
        out.append(
            f"the skeleton sits {-lowest * units.scale_to_cm:.0f} cm below the ground "
            f"(height 0) for most of the clip; its root position may be offset"
        )
    return out
