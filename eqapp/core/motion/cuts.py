"""Where a clip jumps: the body is somewhere else from one frame to the next. A library's
takes written one after another, or a one-frame glitch of the capture. Contact detection
works on the stretches between cuts, and ``eqapp info`` names them: an edit treats the
clip as one take, so its bands run over the jump."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from .motion import Motion
from .roles import FeetError, find_feet, leg_length

# A cut: a step of the hips of CUT legs (20 cm) or more, CUT_RATIO times the median step of
# the CUT_AROUND frames either side (a median: a glitch's way back is a step beside its way
# there). Fast motion at a low frame rate is not one: the frames about it move about as far.
CUT = 0.25
CUT_RATIO = 4.0
CUT_AROUND = 3


def jumps(hips: np.ndarray) -> np.ndarray:
    """Frames the (F, 3) hips path, in leg lengths, jumps to from the frame before."""
    if len(hips) < 3:
        return np.zeros(0, dtype=np.intp)
    step = np.linalg.norm(np.diff(hips, axis=0), axis=1)
    window = sliding_window_view(np.pad(step, CUT_AROUND, mode="edge"), 2 * CUT_AROUND + 1)
    beside = np.median(np.delete(window, CUT_AROUND, axis=1), axis=1)  # not the step itself
    return 1 + np.flatnonzero((step > CUT) & (step > CUT_RATIO * beside))


def body_cuts(motion: Motion) -> np.ndarray:
    """The frames ``motion``'s body jumps to (none for a rig without two legs)."""
    try:
        feet = find_feet(motion)
    except FeetError:
        return np.zeros(0, dtype=np.intp)
    pieces = motion.joint_pieces("positions_fl")  # (3, F) a joint: no (F, J, 3) copy

    def path(j: int) -> np.ndarray:
        return pieces[j].T

    legs = leg_length(motion, feet, path)
    if not legs > 0:
        return np.zeros(0, dtype=np.intp)
    return jumps(np.mean([path(f.hip) for f in feet], axis=0) / legs)


def takes(n_frames: int, cuts) -> list[tuple[int, int]]:
    """The stretches between ``cuts`` (frames the body jumps to) of a clip of ``n_frames``:
    [(first, last)], inclusive, in order."""
    starts = [0, *sorted(int(c) for c in cuts if 0 < c < n_frames)]
    ends = [s - 1 for s in starts[1:]] + [n_frames - 1]
    return list(zip(starts, ends, strict=True))


def take_paths(folder: str | Path, stem: str, count: int) -> list[Path]:
    """Where :func:`takes` of a clip called ``stem`` are written: stem_take01.bvh, …"""
    digits = max(2, len(str(count)))
    return [Path(folder) / f"{stem}_take{k + 1:0{digits}d}.bvh" for k in range(count)]
