"""A long result on screen is let go of, but for its points, while the next is computed
(Session.recompute, Result.let_go): the window draws every frame of it as before (from
float32 copies of its points made with it, on the worker: within 1e-7 of the body's size),
its motion's arrays are free,
and the next result is what it always was. An unedited long result's points hold no End Site
parent's world rotations that nothing else holds."""

from __future__ import annotations

import gc
import weakref

import numpy as np
import pytest

from eqapp.core.document import jobs as jobs_module
from eqapp.core.document.display import FramePoints, display_points
from eqapp.core.document.session import Session
from eqapp.core.motion import motion as motion_module
from eqapp.core.motion.bvh import load_bvh
from eqapp.core.motion.units import guess_units

WALK = "cmu_02_01_walk"
LEGS = ("LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg")


@pytest.fixture(autouse=True)
def _collected():
    """The sessions' reference cycles collected after each test: rectify's plan cache holds
    its references weakly, and a test after these counts the plans still alive."""
    yield
    gc.collect()


def _size(points: np.ndarray) -> float:
    """The largest extent of the points over the clip, any axis (the body and its travel)."""
    return float(np.ptp(points.reshape(-1, 3), axis=0).max())


def _held_session(path, monkeypatch, rectify: bool) -> tuple[Session, list]:
    """A session whose worker's results wait in ``queue`` until delivered (as the window's
    do while a move runs on its thread); every result counts as long."""
    monkeypatch.setattr(jobs_module, "LET_GO_BYTES", 0)
    queue: list = []
    session = Session(post=queue.append, sync=True)
    session.set_state(session.load(path))
    while queue:
        queue.pop(0)()
    if rectify:
        session.set_state(session.with_flags(rectify=True))
        while queue:
            queue.pop(0)()
    session.set_state(session.with_gains(LEGS, "A", 1.4))
    while queue:
        queue.pop(0)()
    return session, queue


@pytest.mark.parametrize("rectify", [False, True])
def test_the_shown_result_keeps_every_frame_while_the_next_is_computed(clip, monkeypatch, rectify):
    session, queue = _held_session(clip(WALK), monkeypatch, rectify)
    shown = session.result
    assert shown is not None and shown.motion is not None
    expected = display_points(shown.motion, session.units, session.ground)
    motion = weakref.ref(shown.motion)
    points = shown.points  # a long result's float32 copies, made with it on the worker
    del shown
    session.set_state(session.with_gains(LEGS, "A", 0.7))  # computed, not yet delivered
    assert len(queue) == 1
    held = session.result
    assert held is not None and held.motion is None and session.output is None
    assert held.points is points  # letting go copies nothing on the window's thread
    gc.collect()
    assert motion() is None  # the edit's arrays went with it: only the points stay
    near = {"rtol": 0, "atol": 1e-7 * _size(expected)}
    for f in (0, 1, len(expected) // 2, len(expected) - 1):
        np.testing.assert_allclose(held.points[f], expected[f], **near)
    np.testing.assert_allclose(held.points[-1, 2], expected[-1, 2], **near)
    np.testing.assert_allclose(np.asarray(held.points), expected, **near)
    assert all(p.dtype == np.float32 for p in held.points._positions)  # half the bytes
    queue.pop(0)()
    assert session.result.motion is not None and session.result.rectified == rectify
    fresh = Session(sync=True)
    fresh.set_state(fresh.load(clip(WALK)))
    fresh.set_state(fresh.with_flags(rectify=rectify))
    fresh.set_state(fresh.with_gains(LEGS, "A", 0.7))
    np.testing.assert_array_equal(session.output.channels, fresh.output.channels)
    np.testing.assert_array_equal(
        np.asarray(session.result.points), np.asarray(fresh.result.points)
    )


def test_a_save_while_the_next_is_computed_writes_the_edit_on_screen(clip, monkeypatch):
    session, queue = _held_session(clip(WALK), monkeypatch, rectify=False)
    session.set_state(session.with_gains(LEGS, "A", 0.7))
    assert session.result.motion is None
    result = session.current_result()  # computed here, as the save does
    assert result is session.result and result.motion is not None
    expected = session.equalizer.apply_matrix(*session.effective_gains())
    np.testing.assert_array_equal(result.motion.channels, expected.channels)
    assert len(queue) == 1
    queue.pop(0)()  # the worker's copy of it is stale now: not shown
    assert session.result is result


def test_a_short_result_stays_whole(clip):
    session = Session(sync=True)
    session.set_state(session.load(clip(WALK)))
    shown = session.result
    session.runner.submit = lambda *args, **kw: None  # the next request never comes back
    session.set_state(session.with_gains(LEGS, "A", 0.7))
    assert session.result is shown and shown.motion is not None  # below LET_GO_BYTES


def test_an_unedited_long_results_points_hold_no_end_site_rotations(clip, monkeypatch):
    # a long clip's world rotations made per joint when read (forced); the first result of a
    # session shares them: its points place its End Sites once rather than keep the
    # rotations their parents' (0.66x the channels at 100,000 frames x 31 joints)
    from eqapp.core.edit.equalizer import Equalizer

    path = clip(WALK)
    units = guess_units(load_bvh(path))
    expected = display_points(load_bvh(path), units, 1.5)
    monkeypatch.setattr(motion_module, "WORLD_WHOLE_BYTES", 0)
    clip_ = load_bvh(path)
    eq = Equalizer(clip_)
    unedited = eq.apply_matrix(np.ones((len(eq.joint_names), len(eq.bands))))
    points = FramePoints(unedited, units, 1.5)
    # placed by the points, not cached on the motion (the equalizer's, alive for the session)
    assert not points._site_R and points._sites is not None
    assert unedited.computed("end_sites") is None
    for f in (0, len(expected) // 2, len(expected) - 1):
        np.testing.assert_array_equal(points[f], expected[f])
    detached = np.asarray(points.detached())
    np.testing.assert_allclose(detached, expected, rtol=0, atol=1e-7 * _size(expected))


@pytest.mark.parametrize("long", [False, True])
def test_the_contact_editors_metrics_build_no_whole_rotations_or_translations(
    clip, monkeypatch, long
):
    # what the window measures after each rectified result (contact_edits.live_metrics):
    # the toes' world rotations alone on the result, the reference's translations not kept
    from eqapp.core.document import contact_edits
    from eqapp.core.edit import equalizer as equalizer_module
    from eqapp.core.feet import rectify as rectify_module

    if long:  # the long-clip paths forced: per-joint world rotations, compact results
        monkeypatch.setattr(motion_module, "WORLD_WHOLE_BYTES", 0)
        monkeypatch.setattr(equalizer_module, "DENSE_ROTATIONS_BYTES", 0)
        monkeypatch.setattr(rectify_module, "COMPACT_RESULT_BYTES", 0)
    session = Session(sync=True)
    session.set_state(session.load(clip(WALK)))
    session.set_state(session.with_flags(rectify=True))
    session.set_state(session.with_gains(LEGS, "A", 1.4))
    output, reference = session.output, session.clip
    had_rotations = output.computed("rotations_fl") is not None
    had_positions = output.computed("global_p") is not None
    metrics = contact_edits.live_metrics(output, reference, session.contacts)
    found = contact_edits.detected(output, session.units)
    assert (output.computed("rotations_fl") is not None) == had_rotations
    # nor the result's (F, J, 3) positions (0.97x the channels, kept on it while shown)
    assert (output.computed("global_p") is not None) == had_positions
    assert reference.computed("local_translations_fl") is None
    assert set(metrics) == {"slide", "penetration", "float", "pelvis_drop"}
    # the same values once the result holds its (F, J, 3) positions, read from those
    output.global_positions()
    assert contact_edits.live_metrics(output, reference, session.contacts) == metrics
    again = contact_edits.detected(output, session.units)
    assert found is not None and again is not None
    for key, mask in found.masks.items():
        np.testing.assert_array_equal(mask, again.masks[key])
    assert (found.ground, found.heights, found.edges) == (again.ground, again.heights, again.edges)


@pytest.mark.parametrize("block", [8192, 7])
def test_the_metrics_per_joint_arrays_give_the_whole_arrays_values(clip, monkeypatch, block):
    from eqapp.core.feet import metrics as metrics_module
    from eqapp.core.feet.contacts import JointPaths
    from eqapp.core.feet.metrics import _bone_change, _jitter
    from eqapp.core.motion.roles import find_feet

    monkeypatch.setattr(metrics_module, "METRIC_BLOCK", block)  # many blocks: the same
    for name in (WALK, "optitrack_arena_louise_long", "perception_neuron_milad_idle"):
        motion, base = load_bvh(clip(name)), load_bvh(clip(name))
        feet = find_feet(motion)
        P, R = motion.global_positions(), motion.global_matrices()
        fresh = load_bvh(clip(name))
        paths = JointPaths(fresh)
        for j in range(motion.skeleton.n_joints):
            np.testing.assert_array_equal(paths(j), P[:, j])
        for f in feet:
            toe = f.toe_position(P, R)
            np.testing.assert_array_equal(paths.toe(f), toe)
        # the jitter and bone change from the whole (F, J, 3) arrays, as they were computed
        jitter = float(np.linalg.norm(np.diff(P * 2.0, n=3, axis=0), axis=-1).mean())
        assert _jitter(JointPaths(motion), None, 2.0) == jitter
        sk = motion.skeleton
        child = np.flatnonzero(sk.parents >= 0)
        length = np.linalg.norm(P[:, child] - P[:, sk.parents[child]], axis=-1)
        rest = np.linalg.norm(base.local_translations()[:, child], axis=-1).mean(axis=0)
        ok = rest > 1e-6
        expected = float(np.max(np.abs(length[:, ok] / rest[ok] - 1.0)))
        assert _bone_change(motion, load_bvh(clip(name))) == expected
