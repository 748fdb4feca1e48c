"""Real clips for the engine tests (the clip_dir fixture comes from tests/conftest.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eqapp.core.motion.bvh import load_bvh
from eqapp.core.motion.info import calibration_jump
from eqapp.core.motion.motion import Motion


def load_clip(clip_dir: Path, name: str, drop_tpose: bool = True) -> Motion:
    """A real clip; cgspeed's CMU files open on a T-pose frame, dropped unless asked."""
    motion = load_bvh(clip_dir / f"{name}.bvh")
    return without_tpose(motion) if drop_tpose else motion


def without_tpose(motion: Motion) -> Motion:
    """``motion`` without its first frame where that is a calibration T-pose, by the rule
    the window trims and ``eqapp info`` warns with (the jog's T-pose jumps only 8.4x the
    typical frame: kept, it hid the clip's first left stance)."""
    return motion if calibration_jump(motion) is None else motion.with_channels(motion.channels[1:])


def frames(motion: Motion, n: int, start: int = 0) -> Motion:
    return motion.with_channels(motion.channels[start : start + n])


def waved(motion: Motion, joints, degrees: float = 6.0) -> Motion:
    """``motion`` with a slow wave of ``degrees`` added to every rotation channel of
    ``joints`` (indices): an earlier operation's edit of a few joints."""
    channels = np.array(motion.channels)
    wave = np.sin(np.arange(motion.n_frames) / 9.0)[:, None]
    for j in joints:
        channels[:, motion.skeleton.rotation_columns[j]] += degrees * wave
    return motion.with_channels(channels)
