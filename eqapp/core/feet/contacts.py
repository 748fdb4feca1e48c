"""Foot contacts: when each heel (ankle) and toe is planted on the ground.

Detected on the *original* clip (the edited one keeps the frame labels): a part is planted
when it is near the ground and slow, with hysteresis, a median filter, short blips dropped
and short gaps filled. Any rig, any rate: lengths are in leg lengths (thigh + shin) and
heights along the motion's own up axis, so a rig in m, mm or inches gives the contacts it
gives in cm; time is in seconds, on a fixed 120 Hz grid the foot paths are resampled to,
so 24, 30, 60 and 120 fps give the same contact times (a 24 fps run's 3-frame stances too).
Below 120 fps a stance's first and last frames fall up to a frame inside its edges on that
grid: Contacts.stance_edges says where they are (rectify's reach is taken there).

A clip can jump: a library's takes one after another, a one-frame glitch. Detection runs on
the stretches between such cuts each on its own (a filter over the jump would spread it over
the steps about it), and no stance runs over a cut: one planted either side stays two.

The ground is a plane fitted to the slow foot samples, not the single lowest frame: CMU
captures drift several centimetres over a walk (a slightly tilted floor calibration). Its
tilt is bounded (MAX_TILT_DEG) and zero unless the stances span several steps, and it holds
only over the floor the stances covered: beyond, it stays level at that floor's edge (an
edit's longer strides, repeated, carried the feet ever farther up a 1.6% tilt: 45 cm over
10,000 frames of a walk).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.ndimage import median_filter
from scipy.signal import butter, filtfilt

from ..motion.cuts import jumps
from ..motion.roles import SIDES, Foot, find_feet, leg_length
from ..motion.units import Units, guess_units

PARTS = ("heel", "toe")

# Lengths in leg lengths (thigh + shin; ~80 cm for the CMU subjects the values were tuned
# on, the cm figures in brackets), times in seconds. Stance speeds of the low-passed points
# stay under ~0.2 legs/s; heel strike and toe-off pass 0.4-0.6 legs/s.
SPEED_IN = 0.25  # legs/s (20 cm/s)
SPEED_OUT = 0.44  # legs/s (35 cm/s)
HEIGHT_IN = 0.0625  # legs (5 cm)
HEIGHT_OUT = 0.0875  # legs (7 cm)
TRIM = 0.0125  # legs (1 cm): a planted point is within this of its lowest in the contact
KEEP_BAND = 0.0375  # legs (3 cm): the ground fit keeps samples this near the low envelope
SMOOTH_HZ = 6.0  # heights: removes marker noise, keeps the steps
SPEED_HZ = 10.0  # speeds: keeps a sprint's 0.1 s stances
STANCE_FRACTION = 0.15  # a planted foot moves at most this fraction of the body's speed
MIN_SECONDS = 0.1  # blips shorter than this are dropped, gaps shorter are filled
GRID_HZ = 120.0  # detection runs on this time grid, whatever the clip's frame rate
TILT_SPAN = 2.0  # legs: a ground tilt is fitted only along axes the stances span this far
MAX_TILT_DEG = 2.0
# legs (4 cm): a stance whose planted point wanders farther than this from its middle is
# a shuffle or a pivot, several stances: anchored as one, the foot would be dragged that far.
DRIFT = 0.05


@dataclass(frozen=True, eq=False)
class Contacts:
    """Per foot and part, a boolean mask (F,); immutable (editing returns a new object).

    ``ground``: plane coefficients (c0, c1, c2): ground height = c0 + c1·h1 + c2·h2 in file
    units, h1 and h2 the horizontal axes (x, z for Y-up), over ``ground_extent`` ((lo, hi)
    of h1 and of h2: the floor the stances covered; None: everywhere), level beyond it.
    ``heights[(foot, part)]``: how high that point sits above the ground when planted (an
    ankle is not on the floor). ``cuts``: the frames the body jumps to (no stance runs over one).
    """

    masks: Mapping[tuple[str, str], np.ndarray]
    up_index: int = 1
    scale_to_cm: float = 1.0
    ground: tuple[float, float, float] = (0.0, 0.0, 0.0)
    heights: Mapping[tuple[str, str], float] = field(default_factory=dict)
    feet: tuple[str, ...] = SIDES
    edges: Mapping[str, Mapping[tuple[int, int], tuple[float, float]]] = field(default_factory=dict)
    ground_extent: tuple[tuple[float, float], tuple[float, float]] | None = None
    cuts: tuple[int, ...] = ()  # frames the body jumps to (eqapp.core.motion.cuts)
    _intervals: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        masks = {}
        for key, mask in self.masks.items():
            arr = np.array(mask, dtype=bool)
            arr.setflags(write=False)
            masks[key] = arr
        object.__setattr__(self, "masks", masks)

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

    def stance_edges(self, foot: str) -> list[tuple[float, float]]:
        """[(first, last), ...] per interval of ``intervals(foot)``: where the stance truly
        starts and ends, in fractional frames (first <= start, last >= end; its own frames
        where detection did not say)."""
        known = self.edges.get(foot, {})
        out = []
        for s, e in self.intervals(foot):
            first, last = known.get((s, e), (s, e))
            out.append((min(float(first), s), max(float(last), e)))
        return out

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
        x1, x2 = points[..., h1], points[..., h2]
        if self.ground_extent is not None:  # level beyond the floor the plane was fitted on
            (lo1, hi1), (lo2, hi2) = self.ground_extent
            # np.clip's values but for a zero's sign, which c0 + c1·x1 + c2·x2 does not keep
            # (it adds the fitted height), without its dispatch: ~20 calls a rectify
            x1 = np.minimum(np.maximum(x1, lo1), hi1)
            x2 = np.minimum(np.maximum(x2, lo2), hi2)
        return c0 + c1 * x1 + c2 * x2

    def _replace(self, masks) -> Contacts:
        # a stance left as it was keeps its edges (looked up by its frames)
        return Contacts(
            masks,
            self.up_index,
            self.scale_to_cm,
            self.ground,
            self.heights,
            self.feet,
            self.edges,
            self.ground_extent,
            self.cuts,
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


class JointPaths:
    """A motion's (F, 3) joint paths, ``paths(j)``, read from what it holds: its
    frames-first positions if made, else its per-joint pieces (``global_positions()`` made
    a result's (F, J, 3) copy, kept on it while shown: the window's contact editor measures
    each result). The pieces read are kept while this is: a long result makes some anew on
    each read (forward kinematics over the joints below the turned ones, when no reader such
    as the window's points holds them)."""

    def __init__(self, motion):
        self._motion = motion
        self._whole = motion.computed("global_p")
        self._parts: Sequence[np.ndarray] = ()
        if self._whole is None:
            self._parts = motion.joint_pieces("positions_fl")
        self._read: dict[int, np.ndarray] = {}
        self.n_frames, self.n_joints = motion.n_frames, motion.skeleton.n_joints

    def __call__(self, j: int) -> np.ndarray:
        """Joint j's (F, 3) path."""
        if self._whole is not None:
            return self._whole[:, j]
        part = self._read.get(j)
        if part is None:
            part = self._read[j] = self._parts[j]
        return np.ascontiguousarray(part.T)

    def toe(self, foot: Foot) -> np.ndarray:
        """(F, 3) the foot's toe point, from the toe joint's path and world rotations alone."""
        return foot.toe_position(self, self._motion.joint_matrices)


def foot_points(
    motion, feet: tuple[Foot, ...], paths: JointPaths | None = None
) -> dict[tuple[str, str], np.ndarray]:
    """(F, 3) world positions of every foot's heel (ankle) and toe point, file units
    (``paths``: the motion's, when already read)."""
    P = JointPaths(motion) if paths is None else paths
    out = {}
    for f in feet:
        out[(f.name, "heel")] = P(f.ankle)
        out[(f.name, "toe")] = P.toe(f)
    return out


def detect_contacts(motion, feet=None, units: Units | None = None) -> Contacts:
    """Contacts of ``motion`` for each foot's heel and toe.

    ``feet``: Foot records from find_feet, or a names override for it. Raises FeetError (a
    ValueError) when the feet cannot be found.
    """
    if feet is None or isinstance(feet, Mapping):
        feet = find_feet(motion, feet)
    units = units or guess_units(motion)
    up, sign = units.up_index, units.up_sign
    paths = JointPaths(motion)
    legs = leg_length(motion, feet, paths) or units.body_length or 1.0
    flip = np.ones(3)
    flip[up] = sign  # heights grow upwards, whichever way the rig's up axis points
    times = np.arange(motion.n_frames) / motion.fps
    grid = _grid(times)
    at = np.clip(np.round(times * GRID_HZ).astype(int), 0, len(grid) - 1)
    hips = np.mean([paths(f.hip) for f in feet], axis=0)  # (F, 3) file units
    pieces = _Pieces(jumps(hips / legs), times, grid, at)
    found = foot_points(motion, feet, paths)
    raw = {k: pieces.resampled(v * flip / legs) for k, v in found.items()}
    # Heights (and the ground) from the 6 Hz paths, speeds from 10 Hz ones: a sprint's
    # 0.1 s stance survives 10 Hz, while a walk's ground and heights stay as tuned.
    points = {k: pieces.each(_lowpass, v, GRID_HZ) for k, v in raw.items()}
    gait = _gait_factor(hips * (flip / legs), pieces, up)
    speed = {k: pieces.each(_slowed_speed, v) / gait for k, v in raw.items()}
    ground, heights, extent = fit_ground(points, speed, up)
    masks = {}
    for key, p in points.items():
        h = p[:, up] - _plane(ground, p, up) - heights[key]
        masks[key] = pieces.each(_planted, speed[key], h, key[1])
        pieces.part(masks[key])
    for f in feet:
        _split_drifts(masks, points, speed, f.name, up)
    edges = {
        f.name: _edges(masks[(f.name, "heel")] | masks[(f.name, "toe")], at, motion.fps)
        for f in feet
    }
    masks = {k: m[at] for k, m in masks.items()}
    c0, c1, c2 = ground
    (lo1, hi1), (lo2, hi2) = (extent * legs).tolist()  # the floor the stances covered
    return Contacts(
        masks,
        up,
        units.scale_to_cm,
        (sign * c0 * legs, sign * c1, sign * c2),
        {k: v * legs for k, v in heights.items()},
        tuple(f.name for f in feet),
        edges,
        ((lo1, hi1), (lo2, hi2)),
        tuple(pieces.cuts),
    )


def _edges(grid_mask: np.ndarray, at: np.ndarray, fps: float) -> dict:
    """{(start, end): (first, last)} per stance of the frames ``grid_mask[at]``: the first and
    last grid samples of the grid stances its first and last frames fall in, in fractional
    frames (at GRID_HZ, the grid's own frames)."""
    planted = grid_mask[at]
    if not planted.any():
        return {}
    # each grid sample's stance start and end (valid on planted samples)
    idx = np.arange(len(grid_mask))
    starts = np.maximum.accumulate(np.where(grid_mask & ~np.r_[False, grid_mask[:-1]], idx, 0))
    ends = np.minimum.accumulate(
        np.where(grid_mask & ~np.r_[grid_mask[1:], False], idx, len(idx))[::-1]
    )[::-1]
    frames = fps / GRID_HZ

    def edge(grid_index: int, frame: int) -> float:
        # within a quarter of a grid sample, the frame itself: a 120 fps clip's own
        # (CMU's 0.0083333 s frames are 120.0005 fps: 0.005 frames off the grid at 10 s)
        t = grid_index * frames
        return float(frame) if abs(t - frame) < 0.25 * frames else float(t)

    return {
        (s, e): (edge(starts[at[s]], s), edge(ends[at[e]], e)) for s, e in mask_intervals(planted)
    }


def _gait_factor(hips: np.ndarray, pieces: _Pieces, up) -> np.ndarray:
    """(G,) how much faster than a walk the body travels: a planted foot rolls faster in a
    run or a sprint, so foot speeds are measured against the body's (the hips' midpoint
    ``hips`` (F, 3) in legs, horizontal, low-passed at 2 Hz): 1 up to STANCE_FRACTION ·
    body speed = SPEED_IN."""
    hips = pieces.resampled(hips)
    hips[:, up] = 0.0
    body = pieces.each(lambda x: _speed(_lowpass(x, GRID_HZ, 2.0)), hips)
    return np.maximum(1.0, STANCE_FRACTION * body / SPEED_IN)


def _slowed_speed(p: np.ndarray) -> np.ndarray:
    return _speed(_lowpass(p, GRID_HZ, SPEED_HZ))


def _planted(speed: np.ndarray, height: np.ndarray, part: str) -> np.ndarray:
    """(G,) a part's contact mask on the grid from its speed and height above its ground."""
    mask = _clean(_hysteresis(speed, height), GRID_HZ)
    if part == "heel":  # a heel rolls off slowly; a toe carries the foot to the end
        mask = _trim(mask, height, GRID_HZ)
    return mask


class _Pieces:
    """The clip's stretches between cuts, on its frames and on the detection grid: paths
    are resampled and filtered a stretch at a time (a filter run over a jump spreads it
    over a second of steps), and no stance runs over a cut (its first frame stays free)."""

    def __init__(self, cuts: np.ndarray, times: np.ndarray, grid: np.ndarray, at: np.ndarray):
        starts = np.searchsorted(grid, times[cuts])
        kept = np.diff(np.r_[0, starts]) > 0  # above 120 fps, cuts a grid sample apart are one
        cuts, starts = cuts[kept], starts[kept]
        self.cuts = cuts.tolist()
        frames = [0, *cuts.tolist(), len(times)]
        self.frames = [slice(a, b) for a, b in pairwise(frames)]
        self.grid = [slice(a, b) for a, b in pairwise([0, *starts.tolist(), len(grid)])]
        self._times, self._grid_times = times, grid
        # a cut frame's own grid sample, and any before the stretch's first
        self._free = [
            slice(min(g, at[c]), max(g, at[c]) + 1) for c, g in zip(cuts, starts, strict=True)
        ]

    def resampled(self, x: np.ndarray) -> np.ndarray:
        """(F, 3) per frame → (G, 3) on the grid, each stretch on its own."""
        t, g = self._times, self._grid_times
        return self._joined(
            [_resampled(x[f], t[f], g[s]) for f, s in zip(self.frames, self.grid, strict=True)]
        )

    def each(self, fn, x: np.ndarray, *args) -> np.ndarray:
        """fn over each stretch of (G, ...) ``x`` (and of the (G, ...) arrays in ``args``)."""
        if len(self.grid) == 1:
            return fn(x, *args)
        return self._joined(
            [fn(x[s], *(a[s] if isinstance(a, np.ndarray) else a for a in args)) for s in self.grid]
        )

    def part(self, mask: np.ndarray) -> None:
        """Frees (in place) each stretch's first frame: a stance either side of a cut stays two."""
        for free in self._free:
            mask[free] = False

    @staticmethod
    def _joined(parts: list[np.ndarray]) -> np.ndarray:
        return parts[0] if len(parts) == 1 else np.concatenate(parts)


def _grid(times: np.ndarray) -> np.ndarray:
    if len(times) < 2:
        return times
    return np.arange(0.0, times[-1] + 0.5 / GRID_HZ, 1.0 / GRID_HZ)


def _resampled(x: np.ndarray, times: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """(F, 3) samples at ``times`` → (G, 3) at ``grid``; monotone cubic (no overshoot)."""
    if len(times) < 2 or (len(grid) == len(times) and np.allclose(grid, times)):
        return np.repeat(x[:1], len(grid), axis=0) if len(grid) != len(x) else x
    if len(times) < 4:
        return np.stack([np.interp(grid, times, x[:, a]) for a in range(3)], axis=1)
    return PchipInterpolator(times, x, axis=0)(grid)


def _speed(p: np.ndarray) -> np.ndarray:
    if len(p) < 2:
        return np.zeros(len(p))
    return np.linalg.norm(np.gradient(p, axis=0), axis=-1) * GRID_HZ


def _lowpass(x: np.ndarray, fps: float, hz: float | None = None) -> np.ndarray:
    # A low-pass keeps the steps and removes marker noise; filtfilt keeps phase.
    hz = SMOOTH_HZ if hz is None else hz
    if fps <= 2 * hz or len(x) <= 9:
        return x
    b, a = butter(2, hz / (fps / 2))
    return filtfilt(b, a, x, axis=0)


def _plane(coef, p: np.ndarray, up: int) -> np.ndarray:
    h1, h2 = _horizontal(up)
    return coef[0] + coef[1] * p[:, h1] + coef[2] * p[:, h2]


def fit_ground(points, speed, up: int) -> tuple[np.ndarray, dict, np.ndarray]:
    """Ground plane and each part's planted height above it, from the slow samples, all in
    leg lengths (points (G, 3) per part, up growing upwards), and the floor they cover:
    (2, 2) the lowest and highest of the planted samples along each horizontal axis.

    Least squares with one intercept per part and a shared tilt, refit twice without the
    samples far above the plane (a foot resting on a step, a slow swing). The tilt is fitted
    only along axes the slow samples span TILT_SPAN legs, and bounded to MAX_TILT_DEG.
    """
    keys = list(points)
    h1, h2 = _horizontal(up)
    rows: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    part: list[np.ndarray] = []
    for i, k in enumerate(keys):
        p = points[k]
        slow = speed[k] < SPEED_IN
        if slow.sum() < 3:  # nothing slow: fall back on the lowest fifth of the frames
            slow = p[:, up] <= np.percentile(p[:, up], 20)
        rows.append(p[slow][:, [h1, h2]])
        ys.append(p[slow, up])
        part.append(np.full(slow.sum(), i))
    X, y, part_of = np.concatenate(rows), np.concatenate(ys), np.concatenate(part)
    onehot = np.eye(len(keys))[part_of]
    spread = np.ptp(X, axis=0) if len(X) else np.zeros(2)
    tilt_ok = spread > TILT_SPAN
    keep = np.ones(len(y), dtype=bool)
    for _ in range(3):
        A = np.hstack([X[:, tilt_ok], onehot])
        coef, *_ = np.linalg.lstsq(A[keep], y[keep], rcond=None)
        tilt = np.zeros(2)
        tilt[tilt_ok] = coef[: tilt_ok.sum()]
        tilt = _bounded(tilt)
        coef = np.concatenate([tilt[tilt_ok], _intercepts(X, y, onehot, keep, tilt)])
        resid = y - A @ coef
        # The planted samples are the low ones: keep a band around the low envelope.
        low = np.array(
            [
                np.percentile(resid[part_of == i], 10) if np.any(part_of == i) else 0.0
                for i in range(len(keys))
            ]
        )
        keep = resid - low[part_of] < KEEP_BAND
    intercepts = coef[tilt_ok.sum() :] + low
    base = float(intercepts.min())
    heights = {k: float(intercepts[i] - base) for i, k in enumerate(keys)}
    planted = X[keep] if keep.any() else X
    extent = (
        np.stack([planted.min(axis=0), planted.max(axis=0)], axis=1)
        if len(planted)
        else np.zeros((2, 2))
    )
    return np.array([base, tilt[0], tilt[1]]), heights, extent


def _bounded(tilt: np.ndarray) -> np.ndarray:
    limit = np.tan(np.deg2rad(MAX_TILT_DEG))
    norm = float(np.linalg.norm(tilt))
    return tilt if norm <= limit else tilt * (limit / norm)


def _intercepts(X, y, onehot, keep, tilt) -> np.ndarray:
    """Per-part intercepts with the tilt held fixed (least squares: the mean residual)."""
    resid = y - X @ tilt
    counts = onehot[keep].sum(axis=0)
    sums = onehot[keep].T @ resid[keep]
    return np.where(counts > 0, sums / np.maximum(counts, 1), 0.0)


def _hysteresis(speed: np.ndarray, height: np.ndarray) -> np.ndarray:
    # Enter when slow and low, leave when fast or high; in between keep the last decision
    # (vectorised: forward-fill the index of the last decisive frame).
    enter = (speed < SPEED_IN) & (height < HEIGHT_IN)
    leave = (speed > SPEED_OUT) | (height > HEIGHT_OUT)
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
    """Cut each contact's ends where the point is more than TRIM above its lowest.

    Slow and low is not yet planted: a heel rolling off (or a toe coming down) moves
    slowly for a while; the other part carries the foot then.
    """
    mask = mask.copy()
    shortest = max(3, round(MIN_SECONDS * fps))
    for s, e in mask_intervals(mask):
        h = height[s : e + 1]
        near = np.flatnonzero(h <= h.min() + TRIM)
        mask[s : e + 1] = False
        if near[-1] - near[0] + 1 >= shortest:
            mask[s + near[0] : s + near[-1] + 1] = True
    return mask


def _split_drifts(masks, points, speed, foot: str, up: int) -> None:
    """Split (in place) each of the foot's stances where a planted point (the heel's over
    its planted frames, the toe's over its own; (G, 3) in legs) wanders more than DRIFT from
    its middle: the foot is let go for MIN_SECONDS where that point moves fastest, and each
    part is checked again."""
    parts = [(masks[(foot, part)], points[(foot, part)], speed[(foot, part)]) for part in PARTS]
    horiz = list(_horizontal(up))
    gap = max(3, round(MIN_SECONDS * GRID_HZ))
    todo = mask_intervals(parts[0][0] | parts[1][0])
    while todo:
        s, e = todo.pop()
        if e - s + 1 < 4 * gap:
            continue  # each part keeps MIN_SECONDS at least
        drift = []
        for mask, p, _ in parts:
            on = s + np.flatnonzero(mask[s : e + 1])
            q = p[on][:, horiz]
            drift.append(np.abs(q - np.median(q, axis=0)).max() if len(on) else 0.0)
        worst = int(np.argmax(drift))
        if drift[worst] <= DRIFT:
            continue
        first = s + gap + gap // 2
        c = first + int(np.argmax(parts[worst][2][first : e - gap - gap // 2 + 1]))
        a, b = c - gap // 2, c - gap // 2 + gap - 1
        for mask, _, _ in parts:
            mask[a : b + 1] = False
        todo += [(s, a - 1), (b + 1, e)]


def _fill_gaps(mask: np.ndarray, longest: int) -> np.ndarray:
    mask = mask.copy()
    for s, e in mask_intervals(~mask):
        if s > 0 and e < len(mask) - 1 and e - s + 1 <= longest:
            mask[s : e + 1] = True
    return mask
