"""Real clips for the engine tests (the clip_dir fixture comes from tests/conftest.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eqapp.core.motion.bvh import load_bvh
from eqapp.core.motion.motion import Motion


def load_clip(clip_dir: Path, name: str, drop_tpose: bool = True) -> Motion:
    """A real clip; cgspeed's CMU files open on a T-pose frame, dropped unless asked."""
    motion = load_bvh(clip_dir / f"{name}.bvh")
    return without_tpose(motion) if drop_tpose else motion


def without_tpose(motion: Motion) -> Motion:
    """``motion`` without its first frame where that is a T-pose: a jump to the second
    frame 10x the typical frame's, or rotations near zero (mean |angle| under a quarter of
    the second frame's). The jog's T-pose jumps only 8.4x: kept, it hid the clip's first
    left stance (the contacts' low-pass rings over it), so the jog measured without it."""
    if motion.n_frames <= 2:
        return motion
    ch = motion.channels
    jump = np.abs(ch[1] - ch[0]).max()
    typical = np.abs(np.diff(ch[1:], axis=0)).max(axis=1).mean()
    rot = [
        i
        for i, name in enumerate(c for chans in motion.skeleton.channels for c in chans)
        if name.endswith("rotation")
    ]
    rest = np.abs(ch[0, rot]).mean() < 0.25 * np.abs(ch[1, rot]).mean() if rot else False
    if jump > 10 * max(typical, 1e-9) or rest:
        return motion.with_channels(ch[1:])
    return motion


def frames(motion: Motion, n: int, start: int = 0) -> Motion:
    return motion.with_channels(motion.channels[start : start + n])
