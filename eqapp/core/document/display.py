"""What the viewport draws, in its own frame: centimetres, Y up, ground at height 0.

Joints and End Sites become one point list with parents, so the renderer draws toe, finger
and head bones too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..motion.motion import Motion
from ..motion.units import Units


@dataclass(frozen=True, eq=False)
class Figure:
    """A skeleton's drawable points: joints first, then End Sites."""

    parents: np.ndarray  # (P,) -1 for a root
    n_joints: int


def figure_of(motion: Motion) -> Figure:
    sk = motion.skeleton
    site_parents = [s.parent for s in sk.end_sites]
    parents = np.concatenate([sk.parents, np.asarray(site_parents, dtype=np.intp)])
    return Figure(parents.astype(np.intp), sk.n_joints)


def to_display_frame(points: np.ndarray, units: Units, ground: float = 0.0) -> np.ndarray:
    """File-unit points (..., 3) → centimetres, Y up, the ground plane at 0."""
    p = np.asarray(points, dtype=np.float64) - units.up_vector * ground
    p *= units.scale_to_cm
    # The turn is a signed permutation of the axes: a column gather, not a (slow) matmul of
    # many rows by a 3×3 (a third of a slider move's display work on a 2,752-frame clip).
    M = _to_y_up(units)
    if np.array_equal(M, np.eye(3)):
        return p
    columns = np.abs(M).argmax(axis=1)
    return p[..., columns] * M[np.arange(3), columns]


def from_display_frame(points: np.ndarray, units: Units, ground: float = 0.0) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64) @ _to_y_up(units)
    return p / units.scale_to_cm + units.up_vector * ground


# Right-handed turns taking each up direction onto +Y (Z-up: x, z, -y as before).
_TO_Y_UP = {
    ("y", 1): np.eye(3),
    ("z", 1): np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),
    ("x", 1): np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]),
    ("y", -1): np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]]),
    ("z", -1): np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),
    ("x", -1): np.array([[0.0, 1, 0], [-1, 0, 0], [0, 0, 1]]),
}


def _to_y_up(units: Units) -> np.ndarray:
    return _TO_Y_UP[(units.up_axis, units.up_sign)]


def display_points(motion: Motion, units: Units, ground: float = 0.0) -> np.ndarray:
    """(F, P, 3) joints then End Sites, in the display frame."""
    points = np.concatenate([motion.global_positions(), motion.end_site_positions()], axis=1)
    return to_display_frame(points, units, ground)


def estimate_ground(motion: Motion, units: Units) -> float:
    """Ground height in file units: a low percentile of the lowest point per frame.

    A percentile, not the minimum, so one noisy frame does not sink the floor.
    """
    points = np.concatenate([motion.global_positions(), motion.end_site_positions()], axis=1)
    lowest = (points[..., units.up_index] * units.up_sign).min(axis=1)
    return float(np.percentile(lowest, 5))
