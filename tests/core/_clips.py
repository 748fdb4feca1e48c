"""Real clips for the engine tests (the clip_dir fixture comes from tests/conftest.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eqapp.core.motion.bvh import load_bvh
from eqapp.core.motion.motion import Motion


def load_clip(clip_dir: Path, name: str, drop_tpose: bool = True) -> Motion:
    """A real clip; cgspeed's CMU files open on a T-pose frame, dropped unless asked."""
    motion = load_bvh(clip_dir / f"{name}.bvh")
    if drop_tpose and motion.n_frames > 2:
        jump = np.abs(motion.channels[1] - motion.channels[0]).max()
        typical = np.abs(np.diff(motion.channels[1:], axis=0)).max(axis=1).mean()
        if jump > 10 * max(typical, 1e-9):
            motion = motion.with_channels(motion.channels[1:])
    return motion


def frames(motion: Motion, n: int, start: int = 0) -> Motion:
    return motion.with_channels(motion.channels[start : start + n])
