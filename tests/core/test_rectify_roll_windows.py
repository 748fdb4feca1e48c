"""The foot roll's smoothing solved on windows around the rolling frames equals the whole
clip's solve (roll._RollSmoothing.smooth_above)."""

from __future__ import annotations

import types

import numpy as np
import pytest

from eqapp.core.feet import rectify as rm
from eqapp.core.feet import reference, roll

from ._rectify_clips import load, long_steps


def _smooth(values: np.ndarray, heel: np.ndarray, fps: float) -> np.ndarray:
    plan = types.SimpleNamespace(
        heel=heel,
        roll_ease=roll._roll_system(np.where(heel, roll.ROLL_HEEL_W, 1.0), fps),
        roll_systems=roll._RollSystems(),
    )
    return roll._RollSmoothing(fps).smooth_above(values, plan)


def _cases():
    rng = np.random.default_rng(3)
    n = 1500
    free = np.zeros(n, dtype=bool)
    stances = np.zeros(n, dtype=bool)
    for s in range(0, n, 150):
        stances[s : s + 90] = True  # heel down 90 of every 150 frames
    spikes = np.zeros(n)
    spikes[[95, 96, 97, 400, 640, 641]] = rng.uniform(0.1, 0.7, 6)
    ends = np.zeros(n)
    ends[[0, 1, 2, n - 3, n - 1]] = 0.5
    near = np.zeros(n)
    near[[300, 420, 560]] = 0.3  # windows that grow into each other on a free clip
    return [
        ("heel pins", spikes, stances, 120.0),
        ("no heel", spikes, free, 120.0),
        ("clip ends", ends, free, 30.0),
        ("merging", near, free, 60.0),
        ("nothing", np.zeros(n), stances, 120.0),
        ("2 fps", near, free, 2.0),  # windows grow a frame at a time at least
    ]


@pytest.mark.parametrize(("name", "values", "heel", "fps"), _cases())
def test_windows_equal_the_whole_clip(monkeypatch, name, values, heel, fps):
    windowed = _smooth(values, heel, fps)
    monkeypatch.setattr(roll, "ROLL_PAD_S", 1e9)  # one window: the whole clip
    whole = _smooth(values, heel, fps)
    assert np.abs(windowed - whole).max() <= 1e-12 * max(values.max(), 1e-9)
    assert (windowed >= values).all()
    if values.any():
        assert windowed.max() > values.max() - 1e-12  # it reaches its peaks


def test_rectify_unchanged_by_the_windows(monkeypatch):
    name = "cmu_02_01_walk"
    original, edited = load(name), long_steps(name)
    windowed = rm.rectify(edited, reference=original)
    monkeypatch.setattr(roll, "ROLL_PAD_S", 1e9)
    reference._PREPARED.clear()
    whole = rm.rectify(edited, reference=original)
    assert np.abs(windowed.global_positions() - whole.global_positions()).max() <= 1e-9
    assert np.abs(np.asarray(windowed.channels) - np.asarray(whole.channels)).max() <= 1e-9


def _windows_one_by_one(frames, pad, n):
    out = []
    for f in frames.tolist():
        start, stop = max(f - pad, 0), min(f + pad + 1, n)
        if out and start <= out[-1][1]:
            out[-1] = (out[-1][0], stop)
        else:
            out.append((start, stop))
    return out


def test_roll_windows_merge_as_frame_by_frame():
    rng = np.random.default_rng(11)
    for _ in range(500):
        n = int(rng.integers(1, 300))
        frames = np.sort(rng.choice(n, int(rng.integers(0, min(n, 30) + 1)), replace=False))
        pad = int(rng.integers(0, 25))
        assert roll._roll_windows(frames, pad, n) == _windows_one_by_one(frames, pad, n)
    assert roll._roll_windows(np.array([3, 9]), 3, 20) == [(0, 13)]  # touching: one range
    assert roll._roll_windows(np.array([3, 10]), 3, 20) == [(0, 14)]  # 7:7 meets too
    assert roll._roll_windows(np.array([3, 11]), 3, 20) == [(0, 7), (8, 15)]
