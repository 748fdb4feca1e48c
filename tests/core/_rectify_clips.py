"""Real clips and the "longer steps" edit for the rectification tests and benchmark."""

from __future__ import annotations

import importlib
from functools import cache
from pathlib import Path

import numpy as np

import eqapp

WALKS = ("cmu_02_01_walk", "cmu_131_01_mj_start_walk_stop", "cmu_131_02_mj_start_walk_stop")
JOG = "cmu_unidentified_jog"
# every walk, run and jump clip: the posture checks and bench_posture run over these
GAITS = (*WALKS, "cmu_131_03_mj_start_hop_stop", JOG, "cmu_01_01_playground_forward_jumps")
LONG_STEPS = {
    "LeftUpLeg": {"A": 1.5},
    "RightUpLeg": {"A": 1.5},
    "LeftLeg": {"A": 1.5},
    "RightLeg": {"A": 1.5},
}
# CMU 131 names its leg joints LeftHip/LeftKnee; the gains go to the same bones.
_ALIASES = {
    "LeftUpLeg": "LeftHip",
    "RightUpLeg": "RightHip",
    "LeftLeg": "LeftKnee",
    "RightLeg": "RightKnee",
}


def clip_dir() -> Path:
    return Path(__file__).resolve().parents[1] / "data"


@cache
def load(name: str) -> eqapp.Motion:
    return eqapp.load_bvh(clip_dir() / f"{name}.bvh")


def gains_for(motion: eqapp.Motion) -> dict:
    names = set(motion.skeleton.names)
    return {(k if k in names else _ALIASES[k]): v for k, v in LONG_STEPS.items()}


def equalizer_available() -> bool:
    """True once eqapp.Equalizer imports (it is being written alongside this code)."""
    try:
        module = importlib.import_module("eqapp.core.edit.equalizer")
    except Exception:  # not there yet, or half-written
        return False
    return hasattr(module, "Equalizer")


@cache
def long_steps(name: str) -> eqapp.Motion:
    """The clip with gain 1.5 on the approximation band of thighs and knees."""
    motion = load(name)
    if equalizer_available():
        return eqapp.Equalizer(motion).apply(gains_for(motion))
    return fallback_long_steps(motion)


def fallback_long_steps(motion: eqapp.Motion, gain: float = 1.5) -> eqapp.Motion:
    """Stand-in for the equalizer: scale the 4 Hz low-passed part of the leg X rotations."""
    from scipy.signal import butter, filtfilt

    sk = motion.skeleton
    b, a = butter(2, 4.0 / (motion.fps / 2))
    ch = np.array(motion.channels)
    for name in gains_for(motion):
        j = sk.index(name)
        col = sk.channel_starts[j] + sk.channels[j].index("Xrotation")
        x = ch[:, col]
        low = filtfilt(b, a, x)
        mean = low.mean()
        ch[:, col] = x + (gain - 1.0) * (low - mean)
    return motion.with_channels(ch)


def roll_inputs(solver, feet) -> list[tuple]:
    """Per foot, what rectify's first roll pass hands ``solver.roller.roll``: (foot, unrolled ankle
    target, toe vector, foot orientations, root offset, allowance)."""
    foot_R = solver._foot_orientations()
    delta = solver._root_offset() * solver.movable[solver.horiz]
    allowance = solver._same_legs() * solver._own_need()
    cases = []
    for f in feet:
        toe_vec = solver._toe_vec_fl(f, foot_R[f.name]).T
        target = solver._ankle_targets(f, toe_vec, delta)[0]
        cases.append((f, target, toe_vec, foot_R[f.name], delta, allowance))
    return cases
