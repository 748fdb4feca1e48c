"""The window's document without Qt or GL: a synchronous runner, values asserted."""

from __future__ import annotations

import numpy as np
import pytest

from eqapp.core.document.session import GAIN_RANGE, Session
from eqapp.core.document.state import ROOT_TRAVEL, Decomposition, EditState, Equalize
from eqapp.core.edit.equalizer import Equalizer

WALK = "cmu_02_01_walk"
LEGS = ("LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg")


@pytest.fixture
def session(clip):
    s = Session(sync=True)
    s.set_state(s.load(clip(WALK)), saved=True)
    return s


@pytest.fixture
def eq(session):
    return Equalizer(session.clip)


def ones(eq) -> dict:
    return dict.fromkeys(eq.bands, 1.0)


def test_a_new_clip_is_decomposed_and_shown_unchanged(session, eq):
    assert session.bands == ["A", "D4", "D3", "D2", "D1"]
    assert not session.busy and not session.dirty
    np.testing.assert_allclose(session.output.channels, session.clip.channels, atol=1e-9)
    assert session.original_points.shape == (344, 31 + 7, 3)


def test_a_gain_gives_what_the_equalizer_gives(session, eq):
    session.set_state(session.with_gains(LEGS, "A", 1.5))
    expected = eq.apply({key: {"A": 1.5} for key in LEGS}, root_gains=ones(eq))
    np.testing.assert_allclose(session.output.channels, expected.channels, rtol=0, atol=1e-12)


def test_gains_are_clamped_to_the_one_range(session):
    lo, hi = GAIN_RANGE
    assert session.with_gains(["Hips"], "A", 99.0).equalize.gain("Hips", "A") == hi
    assert session.with_gains(["Hips"], "A", -5.0).equalize.gain("Hips", "A") == lo


def test_root_travel_is_a_channel_of_the_selection_not_a_joint(session, eq):
    session.set_selection(["LeftUpLeg"], root_travel=True)
    assert session.selection == ("LeftUpLeg",)
    assert session.selected.labels() == (ROOT_TRAVEL, "LeftUpLeg")
    session.set_state(session.with_selected_gain("D1", 0.0))
    state = session.state.equalize
    assert state.root_gains == (("D1", 0.0),)
    assert state.gains == (("LeftUpLeg", (("D1", 0.0),)),)
    expected = eq.apply({"LeftUpLeg": {"D1": 0.0}}, root_gains={**ones(eq), "D1": 0.0})
    np.testing.assert_allclose(session.output.channels, expected.channels, rtol=0, atol=1e-12)


def test_selected_gain_reads_mixed_values_and_the_reset_clears_only_the_selection(session):
    session.set_state(session.with_gains(["LeftLeg"], "A", 2.0))
    session.set_selection(["LeftLeg", "RightLeg"])
    assert session.selected_gain("A") == (2.0, True)
    session.set_state(session.with_gains(["Spine"], "D2", 0.5))
    session.set_selection([], root_travel=True)
    session.set_state(session.with_selected_gain("A", 0.25))
    session.set_selection(["LeftLeg"], root_travel=True)
    session.set_state(session.with_selection_reset())
    assert session.state.equalize == Equalize.of({"Spine": {"D2": 0.5}})


def test_gain_table_has_the_root_travel_first_and_selects_by_row(session):
    session.set_state(session.with_all_gains({"Hips": {"A": 2.0}}, {"D1": 0.5}))
    table = session.gain_table()
    assert table.rows[:2] == (ROOT_TRAVEL, "Hips") and table.bands == tuple(session.bands)
    assert table.values.shape == (32, 5)
    assert table.values[0, 4] == 0.5 and table.values[1, 0] == 2.0
    assert table.values.sum() == pytest.approx(32 * 5 - 0.5 + 1.0)
    session.select_gain_row(0)
    assert session.selected.root_travel and session.selection == ()
    assert session.plotted_joints() == ["Hips"]  # the root joint's channels hold the travel
    session.select_gain_row(2)
    assert session.selection == (session.clip.skeleton.names[1],)


def test_mute_and_solo_fold_into_the_gains(session, eq):
    session.set_state(session.with_flags(muted=frozenset({"A"})))
    muted = eq.apply({"*": {"A": 0.0}}, root_gains={**ones(eq), "A": 0.0})
    np.testing.assert_allclose(session.output.channels, muted.channels, rtol=0, atol=1e-12)
    session.set_state(session.with_flags(soloed=frozenset({"D1"})))
    solo = {b: (1.0 if b == "D1" else 0.0) for b in eq.bands}
    expected = eq.apply({"*": solo}, root_gains=solo)
    np.testing.assert_allclose(session.output.channels, expected.channels, rtol=0, atol=1e-12)


def test_undo_restores_the_previous_state_exactly(session):
    before, shown = session.state, session.output.channels.copy()
    session.set_state(session.with_gains(LEGS, "A", 1.7))
    session.set_state(session.with_decomposition(levels=3))
    assert session.bands == ["A", "D3", "D2", "D1"]
    session.set_state(before)
    assert session.state is before and session.bands == ["A", "D4", "D3", "D2", "D1"]
    np.testing.assert_array_equal(session.output.channels, shown)
    assert not session.dirty


def test_a_gain_on_a_band_the_split_lacks_stays_in_the_state(session):
    session.set_state(session.with_gains(["LeftLeg"], "D4", 2.0))
    session.set_state(session.with_decomposition(levels=3))
    assert session.gain("LeftLeg", "D4") == 2.0
    assert session.effective_gains()[0].shape == (31, 4)
    assert np.all(session.effective_gains()[0] == 1.0)


def test_a_drag_is_many_states_and_one_step_back(session, eq):
    """What the window records for a drag: the state before it; every step in between is
    shown and replaced, and going back to the state before is exact."""
    before = session.state
    for g in np.linspace(1.0, 2.0, 12)[1:]:
        session.set_state(session.with_gains(LEGS, "A", g))
    np.testing.assert_allclose(
        session.output.channels,
        eq.apply({key: {"A": 2.0} for key in LEGS}, root_gains=ones(eq)).channels,
        atol=1e-12,
    )
    session.set_state(before)
    np.testing.assert_allclose(session.output.channels, session.clip.channels, atol=1e-9)


def test_dirty_flag_transitions(session):
    seen = []
    session.dirty_changed.connect(seen.append)
    first = session.with_gains(["Hips"], "A", 2.0)
    session.set_state(first)
    session.set_state(session.with_gains(["Hips"], "A", 2.5))
    assert seen == [True]
    session.set_state(session.with_gains(["Hips"], "A", 1.0))  # back to what was saved
    assert seen == [True, False] and not session.dirty
    session.set_state(first)
    session.mark_saved(first)
    assert seen == [True, False, True, False]
    session.set_state(session.with_gains(["Hips"], "A", 0.5))
    session.mark_saved(first)  # a save of an older state keeps the newer edit unsaved
    assert session.dirty and seen[-1] is True
    session.set_selection(["Hips"])  # the selection is no edit
    session.set_frame(10)
    assert seen == [True, False, True, False, True]


def test_current_result_computes_the_newest_state_when_the_worker_lags(clip):
    """A save during a drag: the worker's results have not come back to this thread."""
    queued = []
    session = Session(post=queued.append, sync=True)
    session.set_state(session.load(clip(WALK)), saved=True)
    while queued:
        queued.pop(0)()
    eq = Equalizer(session.clip)
    for g in (1.2, 1.4, 1.6):
        session.set_state(session.with_gains(LEGS, "A", g))
    assert session.busy and len(queued) == 3
    result = session.current_result()
    expected = eq.apply({key: {"A": 1.6} for key in LEGS}, root_gains=ones(eq))
    np.testing.assert_allclose(result.motion.channels, expected.channels, atol=1e-12)
    assert session.result is result
    for deliver in queued:  # stale outcomes of 1.2 and 1.4 (and 1.6 again) arrive late
        deliver()
    assert session.result is result and not session.busy


def test_current_result_decomposes_when_the_bands_are_not_back(clip):
    queued = []
    session = Session(post=queued.append, sync=True)
    session.set_state(session.load(clip(WALK)))
    assert session.equalizer is None
    result = session.current_result()
    assert session.bands == ["A", "D4", "D3", "D2", "D1"]
    np.testing.assert_allclose(result.motion.channels, session.clip.channels, atol=1e-9)


def test_new_clip_keeps_decomposition_and_rectify_and_drops_a_stale_selection(session, clip):
    session.set_state(session.with_decomposition(wavelet="db2"))
    session.set_state(session.with_flags(rectify=False))
    session.set_selection(["LeftLeg"])
    optitrack = session.load(clip("optitrack_arena_louise_long"))
    assert optitrack.decomposition == Decomposition(wavelet="db2")
    assert optitrack.equalize == Equalize() and optitrack.clip_stamp.size > 0
    session.set_state(optitrack)
    assert session.selection == () and session.frame == 0


def test_a_failed_decomposition_is_reported_not_raised(session):
    messages = []
    session.failed.connect(messages.append)
    session.set_state(session.with_decomposition(wavelet="db4", levels=40))
    assert len(messages) == 1 and messages[0].startswith("decompose failed:")


def test_edit_state_values_compare_by_value():
    a = EditState().with_equalize(Equalize.of({"Hips": {"A": 2.0, "D1": 1.0}}))
    b = EditState().with_equalize(Equalize.of({"Hips": {"A": 2.0}, "Spine": {"D1": 1.0}}))
    assert a.edit_key() == b.edit_key() and a.equalize == b.equalize
    assert a.equalize.gains == (("Hips", (("A", 2.0),)),)
    with pytest.raises(AttributeError):
        a.rectify = True  # frozen


def test_a_preset_lays_its_gains_over_the_current_ones(session):
    from eqapp.core.document.presets import Preset

    session.set_state(session.with_gains(["Spine"], "D1", 0.5))
    preset = Preset("p", "", {"LeftLeg": {"A": 1.5, "D9": 2.0}, "Spine": {"D2": 2.0}})
    state = session.with_preset(preset)
    assert state.equalize == Equalize.of({"LeftLeg": {"A": 1.5}, "Spine": {"D1": 0.5, "D2": 2.0}})
    empty = Session(sync=True)
    with pytest.raises(ValueError, match="open a clip first"):
        empty.with_preset(preset)


def test_a_gain_change_is_sent_to_compute_before_the_panels_hear_of_it(session):
    """The worker starts on the result while the panels listen (with the synchronous runner
    here, the result of the new gains is already in when they are told)."""
    seen = []
    session.gains_changed.connect(lambda: seen.append(session.result.key))
    session.set_state(session.with_gains(LEGS, "A", 1.5))
    assert seen == [session.result_key()]


def test_the_frame_on_screen_is_made_with_the_result_not_in_the_paint(session):
    session.set_frame(7)
    session.set_state(session.with_gains(LEGS, "A", 1.5))
    points = session.result.points
    assert points._last is not None and points._last[0] == 7  # made where the result was
    np.testing.assert_array_equal(points[7], np.asarray(points)[7])


def test_the_plotted_joint_is_the_first_selected_that_moves_and_its_channels_come_made(
    session, monkeypatch
):
    from eqapp.core.motion.motion import Motion

    sk = session.clip.skeleton
    channels = [session.clip.joint_channels([j]) for j in range(sk.n_joints)]
    flat = next(sk.names[j] for j, c in enumerate(channels) if c.size and not np.ptp(c))
    moving = next(sk.names[j] for j, c in enumerate(channels) if j and np.ptp(c) > 1e-3)
    session.set_selection([flat, moving])
    assert session.plotted_joint() == moving  # a flat line shows nothing of an edit
    session.set_selection([flat])
    assert session.plotted_joint() == flat
    session.set_selection([])
    assert session.plotted_joint() is None and session._apply_request().plotted is None
    session.set_selection([flat, moving])
    session.set_state(session.with_gains([moving], "A", 1.4))
    request = session._apply_request()
    assert request.plotted == sk.index(moving)
    read = []
    joint_channels = Motion.joint_channels
    monkeypatch.setattr(
        Motion,
        "joint_channels",
        lambda m, joints: read.append(list(joints)) or joint_channels(m, joints),
    )
    request()  # on the worker: the plotted joint's Euler angles made there, not in the plot
    assert read == [[sk.index(moving)]]
