"""Foot contacts: when each heel (ankle) and toe is planted on the ground.

Detected on the *original* clip (the edited one keeps the frame labels): a part is planted
when it is near the ground and slow, with hysteresis, a median filter, short blips dropped
and short gaps filled. Thresholds are in centimetres and seconds (through guess_units and
the frame rate), so a clip gives the same contacts at 30, 100 or 120 fps.

The ground is a plane fitted to the slow foot samples, not the single lowest frame: CMU
captures drift several centimetres over a walk (a slightly tilted floor calibration).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import median_filter
from scipy.signal import butter, filtfilt

from ..motion.feet import SIDES, Foot, find_feet
from ..motion.units import Units, guess_units

PARTS = ("heel", "toe")

# Tuned on the CMU walks and jog (see tests/core/test_contacts.py): stance speeds of the
# low-passed points stay under ~15 cm/s, heel strike and toe-off pass 30–50 cm/s.
SPEED_IN_CM_S = 20.0
SPEED_OUT_CM_S = 35.0
HEIGHT_IN_CM = 5.0
HEIGHT_OUT_CM = 7.0
SMOOTH_HZ = 6.0
TRIM_CM = 1.0  # a planted point is within this of its lowest height in the contact
MIN_SECONDS = 0.1  # blips shorter than this are dropped, gaps shorter are filled (≥ 3 frames)


@dataclass(frozen=True, eq=False)
class Contacts:
    """Per foot and part, a boolean mask (F,); immutable (editing returns a new object).

    ``ground``: plane coefficients (c0, c1, c2): ground height = c0 + c1·h1 + c2·h2 in file
    units, h1 and h2 the horizontal axes (x, z for Y-up). ``heights[(foot, part)]``: how high
    that point sits above the ground when planted (an ankle is not on the floor).
    """

    masks: Mapping[tuple[str, str], np.ndarray]
    up_index: int = 1
    scale_to_cm: float = 1.0
    ground: tuple[float, float, float] = (0.0, 0.0, 0.0)
    heights: Mapping[tuple[str, str], float] = field(default_factory=dict)
    feet: tuple[str, ...] = SIDES

    def __post_init__(self) -> None:
        masks = {}
        for key, mask in self.masks.items():
            arr = np.array(mask, dtype=bool)
            arr.setflags(write=False)
            masks[key] = arr
        object.__setattr__(self, "masks", masks)
        object.__setattr__(self, "_intervals", {})

    @property
    def n_frames(self) -> int:
        return len(next(iter(self.masks.values())))

    def mask(self, foot: str, part: str = "any") -> np.ndarray:
        self._check_foot(foot)
        if part == "any":
            return self.masks[(foot, "heel")] | self.masks[(foot, "toe")]
        if part not in PARTS:
            raise ValueError(f"unknown contact part {part!r}; expected heel, toe or any")
        return self.masks[(foot, part)]

    def intervals(self, foot: str, part: str = "any") -> list[tuple[int, int]]:
        """[(start, end_inclusive), ...] of the frames in contact (derived once: the
        timeline paints them on every playback tick)."""
        key = (foot, part)
        if key not in self._intervals:
            self._intervals[key] = tuple(mask_intervals(self.mask(foot, part)))
        return list(self._intervals[key])

    def to_list(self) -> list[dict]:
        return [
            {"foot": foot, "start": s, "end": e}
            for foot in self.feet
            for s, e in self.intervals(foot)
        ]

    @classmethod
    def from_list(cls, motion, items: Iterable[Mapping], like: Contacts | None = None) -> Contacts:
        """Contacts from [{"foot": "left", "start": s, "end": e}, ...] (both parts planted).

        The ground comes from ``like`` when given, else from the clip's own detection.
        """
        base = like if like is not None else detect_contacts(motion)
        n = motion.n_frames
        masks = {(f, p): np.zeros(n, dtype=bool) for f in base.feet for p in PARTS}
        for i, item in enumerate(items):
            foot, start, end = _checked_item(i, item, base.feet, n)
            for p in PARTS:
                masks[(foot, p)][start : end + 1] = True
        return base._replace(masks)

    def add(self, foot: str, start: int, end: int) -> Contacts:
        """A copy with ``foot`` planted (heel and toe) on frames start..end inclusive."""
        foot, start, end = _checked_item(
            0, {"foot": foot, "start": start, "end": end}, self.feet, self.n_frames
        )
        masks = {k: v.copy() for k, v in self.masks.items()}
        for p in PARTS:
            masks[(foot, p)][start : end + 1] = True
        return self._replace(masks)

    def remove(self, foot: str, frame: int) -> Contacts:
        """A copy without the contact interval of ``foot`` that covers ``frame``."""
        self._check_foot(foot)
        masks = {k: v.copy() for k, v in self.masks.items()}
        for s, e in self.intervals(foot):
            if s <= frame <= e:
                for p in PARTS:
                    masks[(foot, p)][s : e + 1] = False
        return self._replace(masks)

    def ground_height(self, points: np.ndarray) -> np.ndarray:
        """Ground height (file units) under points (..., 3)."""
        h1, h2 = _horizontal(self.up_index)
        c0, c1, c2 = self.ground
        return c0 + c1 * points[..., h1] + c2 * points[..., h2]

    def _replace(self, masks) -> Contacts:
        return Contacts(
            masks, self.up_index, self.scale_to_cm, self.ground, self.heights, self.feet
        )

    def _check_foot(self, foot: str) -> None:
        if foot not in self.feet:
            raise ValueError(f"unknown foot {foot!r}; expected one of {', '.join(self.feet)}")


def _checked_item(i: int, item: Mapping, feet, n: int) -> tuple[str, int, int]:
    try:
        foot, start, end = item["foot"], int(item["start"]), int(item["end"])
    except (KeyError, TypeError, ValueError):
        raise ValueError(
            f"contact {i}: expected {{'foot', 'start', 'end'}}, got {item!r}"
        ) from None
    if foot not in feet:
        raise ValueError(f"contact {i}: unknown foot {foot!r}; expected one of {', '.join(feet)}")
    if start > end:
        raise ValueError(f"contact {i}: start {start} is after end {end}")
    if start < 0 or end >= n:
        raise ValueError(f"contact {i}: frames {start}..{end} are outside 0..{n - 1}")
    return foot, start, end


def mask_intervals(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    return [(int(s), int(e)) for s, e in zip(starts, ends, strict=True)]


def _horizontal(up: int) -> tuple[int, int]:
    h = [a for a in range(3) if a != up]
    return h[0], h[1]


# -- detection ------------------------------------------------------------------------------


def foot_points(motion, feet: tuple[Foot, ...]) -> dict[tuple[str, str], np.ndarray]:
    """(F, 3) world positions of every foot's heel (ankle) and toe point, file units."""
    P, R = motion.global_positions(), motion.global_matrices()
    out = {}
    for f in feet:
        out[(f.name, "heel")] = P[:, f.ankle]
        out[(f.name, "toe")] = f.toe_position(P, R)
    return out


def detect_contacts(motion, feet=None, units: Units | None = None) -> Contacts:
    """Contacts of ``motion`` for each foot's heel and toe.

    ``feet``: Foot records from find_feet, or a names override for it. Raises FeetError (a
    ValueError) when the feet cannot be found.
    """
    if feet is None or isinstance(feet, Mapping):
        feet = find_feet(motion.skeleton, feet)
    units = units or guess_units(motion)
    up, cm, fps = units.up_index, units.scale_to_cm, motion.fps
    points = {k: _lowpass(v * cm, fps) for k, v in foot_points(motion, feet).items()}
    speed = {
        k: np.linalg.norm(np.gradient(v, axis=0), axis=-1) * fps if len(v) > 1 else np.zeros(len(v))
        for k, v in points.items()
    }
    ground_cm, heights_cm = fit_ground(points, speed, up)
    masks = {}
    for key, p in points.items():
        h = p[:, up] - _plane(ground_cm, p, up) - heights_cm[key]
        masks[key] = _clean(_hysteresis(speed[key], h), fps)
        if key[1] == "heel":  # a heel rolls off slowly; a toe carries the foot to the end
            masks[key] = _trim(masks[key], h, fps)
    c0, c1, c2 = ground_cm
    return Contacts(
        masks,
        up,
        cm,
        (c0 / cm, c1, c2),
        {k: v / cm for k, v in heights_cm.items()},
        tuple(f.name for f in feet),
    )


def _lowpass(x: np.ndarray, fps: float) -> np.ndarray:
    # A 6 Hz low-pass keeps the walk's steps and removes marker noise; filtfilt keeps phase.
    if fps <= 2 * SMOOTH_HZ or len(x) <= 9:
        return x
    b, a = butter(2, SMOOTH_HZ / (fps / 2))
    return filtfilt(b, a, x, axis=0)


def _plane(coef, p: np.ndarray, up: int) -> np.ndarray:
    h1, h2 = _horizontal(up)
    return coef[0] + coef[1] * p[:, h1] + coef[2] * p[:, h2]


def fit_ground(points, speed, up: int) -> tuple[np.ndarray, dict]:
    """Ground plane (cm) and each part's planted height above it, from the slow samples.

    Least squares with one intercept per part and a shared tilt, refit twice without the
    samples far above the plane (a foot resting on a step, a slow swing).
    """
    keys = list(points)
    h1, h2 = _horizontal(up)
    rows, ys, part = [], [], []
    for i, k in enumerate(keys):
        p = points[k]
        slow = speed[k] < SPEED_IN_CM_S
        if slow.sum() < 3:  # nothing slow: fall back on the lowest fifth of the frames
            slow = p[:, up] <= np.percentile(p[:, up], 20)
        rows.append(p[slow][:, [h1, h2]])
        ys.append(p[slow, up])
        part.append(np.full(slow.sum(), i))
    X, y, part = np.concatenate(rows), np.concatenate(ys), np.concatenate(part)
    onehot = np.eye(len(keys))[part]
    spread = np.ptp(X, axis=0) if len(X) else np.zeros(2)
    tilt_ok = spread > 50.0  # fit a tilt only over a metre-scale walk, not in place
    keep = np.ones(len(y), dtype=bool)
    for _ in range(3):
        A = np.hstack([X[:, tilt_ok], onehot])
        coef, *_ = np.linalg.lstsq(A[keep], y[keep], rcond=None)
        resid = y - A @ coef
        # The planted samples are the low ones: keep a band around the low envelope.
        low = np.array(
            [
                np.percentile(resid[part == i], 10) if np.any(part == i) else 0.0
                for i in range(len(keys))
            ]
        )
        keep = resid - low[part] < 3.0
    tilt = np.zeros(2)
    tilt[tilt_ok] = coef[: tilt_ok.sum()]
    intercepts = coef[tilt_ok.sum() :] + low
    base = float(intercepts.min())
    heights = {k: float(intercepts[i] - base) for i, k in enumerate(keys)}
    return np.array([base, tilt[0], tilt[1]]), heights


def _hysteresis(speed: np.ndarray, height: np.ndarray) -> np.ndarray:
    # Enter when slow and low, leave when fast or high; in between keep the last decision
    # (vectorised: forward-fill the index of the last decisive frame).
    enter = (speed < SPEED_IN_CM_S) & (height < HEIGHT_IN_CM)
    leave = (speed > SPEED_OUT_CM_S) | (height > HEIGHT_OUT_CM)
    decisive = enter | leave
    idx = np.where(decisive, np.arange(len(speed)), -1)
    idx = np.maximum.accumulate(idx)
    state = np.where(idx >= 0, enter[np.maximum(idx, 0)], False)
    return state


def _clean(mask: np.ndarray, fps: float) -> np.ndarray:
    size = max(3, round(0.04 * fps) | 1)
    mask = median_filter(mask.astype(np.uint8), size=size, mode="nearest").astype(bool)
    shortest = max(3, round(MIN_SECONDS * fps))
    mask = _fill_gaps(mask, shortest)
    for s, e in mask_intervals(mask):
        if e - s + 1 < shortest:
            mask[s : e + 1] = False
    return mask


def _trim(mask: np.ndarray, height: np.ndarray, fps: float) -> np.ndarray:
    """Cut each contact's ends where the point is more than TRIM_CM above its lowest.

    Slow and low is not yet planted: a heel rolling off (or a toe coming down) moves
    slowly for a while; the other part carries the foot then.
    """
    mask = mask.copy()
    shortest = max(3, round(MIN_SECONDS * fps))
    for s, e in mask_intervals(mask):
        h = height[s : e + 1]
        near = np.flatnonzero(h <= h.min() + TRIM_CM)
        mask[s : e + 1] = False
        if near[-1] - near[0] + 1 >= shortest:
            mask[s + near[0] : s + near[-1] + 1] = True
    return mask


def _fill_gaps(mask: np.ndarray, longest: int) -> np.ndarray:
    mask = mask.copy()
    for s, e in mask_intervals(~mask):
        if s > 0 and e < len(mask) - 1 and e - s + 1 <= longest:
            mask[s : e + 1] = True
    return mask
