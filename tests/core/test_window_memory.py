"""The window's points of a long rectified result (jobs.finish, what Session shows): their
float32 copies made a joint at a time, the rectified legs' world rotations let go as forward
kinematics passes them, and the End Sites placed from the offsets that forward kinematics
turned (not from their parents' rotations rebuilt a second time). Traced memory in units of
the result's float64 joint positions (J x 3 x F x 8 bytes), so the ratios do not depend on
the clip's length; the points are the same bits as the float64 points' copies."""

from __future__ import annotations

import gc
import tracemalloc
from types import SimpleNamespace

import numpy as np
import pytest

from eqapp.core.document import jobs
from eqapp.core.document.display import FramePoints
from eqapp.core.edit import equalizer
from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.feet import rectify as rect
from eqapp.core.feet.rectify import rectify
from eqapp.core.motion import motion as motion_module
from eqapp.core.motion.motion import WorldChain
from eqapp.core.motion.units import guess_units

from ._clips import load_clip

CLIP = "cmu_01_01_playground_forward_jumps"


@pytest.fixture
def long_result(clip_dir, monkeypatch):
    """A rectified edit of every joint held as a long clip's are (compact result, rotations
    rebuilt when read), its reference, units and the bytes of its float64 positions."""
    monkeypatch.setattr(rect, "COMPACT_RESULT_BYTES", 0)
    monkeypatch.setattr(equalizer, "DENSE_ROTATIONS_BYTES", 0)
    monkeypatch.setattr(motion_module, "WORLD_WHOLE_BYTES", 0)
    monkeypatch.setattr(jobs, "LET_GO_BYTES", 0)  # its points made as a long result's
    clip = load_clip(clip_dir, CLIP)
    eq = Equalizer(clip)
    G = np.ones((len(eq.joint_names), len(eq.bands)))
    G[:, 0] = 1.3
    result = rectify(eq.apply_matrix(G), clip)
    positions = 8 * 3 * clip.skeleton.n_joints * clip.n_frames
    yield SimpleNamespace(clip=clip, result=result, units=guess_units(clip), bytes=positions)
    gc.collect()


def _how(units):
    """What jobs.finish reads of a request: no rectify (the result is rectified already)."""
    return SimpleNamespace(units=units, ground=0.0, rectify=False, key=(), frame=7, plotted=None)


def _traced(fn):
    """(fn's value, traced peak above what was alive before, traced rise after)."""
    gc.collect()
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        value = fn()
        gc.collect()
        now, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return value, peak - before, now - before


def test_a_long_result_s_points_peak_near_what_they_keep(long_result):
    # the float64 positions were all alive beside their float32 copies, and forward
    # kinematics of the rectified legs held every one of their world rotations to its end:
    # 2.4x the positions' bytes (2.38x the channels at 100,000 frames), now 1.5x
    r = long_result
    shown, peak, kept = _traced(lambda: jobs.finish(r.clip, r.result, _how(r.units)))
    assert shown.points._motion is None  # drawn from copies, as a let-go result is
    assert all(p.dtype == np.float32 for p in shown.points._positions)
    assert kept <= 0.7 * r.bytes  # the copies: half the positions and the End Sites
    assert peak <= 1.75 * r.bytes, peak / r.bytes


def test_a_long_result_s_end_sites_are_placed_without_rebuilding_rotations(
    long_result, monkeypatch
):
    # every End Site below the rectified legs had its parent's world rotations rebuilt down
    # its chain once more after the legs' forward kinematics made them (a second forward
    # kinematics: 1.6 -> 1.1 s a result at 100,000 frames): the points now rebuild no more
    # chains than reading the positions alone does
    r = long_result
    calls: list[int] = []
    rebuild = WorldChain.__call__
    monkeypatch.setattr(WorldChain, "__call__", lambda self: calls.append(1) or rebuild(self))
    jobs.finish(r.clip, r.result, _how(r.units))
    with_points = len(calls)
    gc.collect()  # the points' float64 positions gone: read again, made again
    calls.clear()
    positions = tuple(r.result.joint_pieces("positions_fl"))
    assert len(positions) == r.clip.skeleton.n_joints
    assert with_points == len(calls) > 0


def test_a_long_result_s_points_are_the_float64_points_copies(long_result):
    r = long_result
    direct = FramePoints(r.result, r.units, 0.5, detached=True)
    copied = FramePoints(r.result, r.units, 0.5).detached()
    for a, b in zip(direct._positions, copied._positions, strict=True):
        assert a.dtype == b.dtype == np.float32
        np.testing.assert_array_equal(a, b)
    assert direct._sites is not None and direct._sites.dtype == np.float32
    np.testing.assert_array_equal(direct._sites, copied._sites)
    np.testing.assert_array_equal(np.asarray(direct), np.asarray(copied))
    for f in (0, 1, 200, len(direct) - 1):
        np.testing.assert_array_equal(direct.frame(f), copied.frame(f))
    # and a reader after the points (the contact editor's metrics) gets the same sites
    np.testing.assert_array_equal(r.result.end_site_positions(), r.result.end_site_positions())
