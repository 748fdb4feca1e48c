"""The knee swing "Longer steps" adds survives rectify (issue #10): the foot roll and the
hips' drop share the reach, a roll turns the foot about its ankle off the ground, and
optimize mode keeps the fast solve's legs where the edit changed them."""

from __future__ import annotations

import numpy as np
import pytest

import eqapp
from eqapp.core.feet import rectify as rm
from eqapp.core.feet import roll as roll_module
from eqapp.core.feet import rows
from eqapp.core.feet.contacts import GRID_HZ, detect_contacts
from eqapp.core.feet.ik import REACH_MARGIN
from eqapp.core.feet.metrics import foot_metrics
from eqapp.core.feet.posture import (
    LIMIT_MARGIN_DEG,
    knee_flexion,
    knee_past_range,
    pelvis_drop,
    stride_swing_ratio,
)
from eqapp.core.motion.units import guess_units

from ._clips import load_clip
from ._rectify_clips import GAITS, JOG, gains_for, roll_inputs

CASES = [(name, mode) for name in GAITS for mode in ("fast", "optimize")]


def _clip(clip_dir, name):
    original = load_clip(clip_dir, name)
    feet = rm.find_feet(original.skeleton)
    contacts = detect_contacts(original, feet, guess_units(original))
    edited = eqapp.Equalizer(original).apply(gains_for(original))
    return original, edited, feet, contacts


@pytest.mark.parametrize(("name", "mode"), CASES, ids=[f"{n}-{m}" for n, m in CASES])
def test_the_large_step_edit_keeps_its_stride_swing_in_both_modes(clip_dir, name, mode):
    # Before: the hop 1.29 fast / 1.27 optimize (the foot rolled for the whole reach and
    # the hips came down too: its knee bent 34 degrees against the edit's 7 before a
    # toe-first landing), the jog 1.299 / 1.296, cmu_01_01 1.28 optimized (its legs were
    # pulled back to the edit's angles in the swing).
    original, edited, feet, contacts = _clip(clip_dir, name)
    fixed = rm.rectify(edited, original, contacts, mode=mode, feet=feet)
    assert stride_swing_ratio(fixed, original, feet, contacts) >= 1.3
    m = foot_metrics(fixed, reference=original, contacts=contacts, feet=feet)
    assert m["slide_mean_cm"] <= 0.05 and m["penetration_max_mm"] <= 2.0
    assert m["root_travel_cm"] >= 1.15 * m["reference_root_travel_cm"]
    assert pelvis_drop(edited, fixed) <= 3.0
    assert knee_past_range(fixed, original, feet).max() <= LIMIT_MARGIN_DEG


def test_a_push_off_on_a_straight_leg_keeps_it_straight(clip_dir):
    # The jog pushes off its toe with the knee straight (0 degrees). The foot rolled for the
    # whole reach, then the hips came down 3.7 cm for the frames a 40-degree roll could
    # not reach: the planted leg, shorter than its target's distance, bent 32 degrees and
    # the trailing knee came 12 cm forward. Rolled only for what the drop leaves, the leg is
    # stretched to its reach (REACH_MARGIN of its length, plus the limit's margin).
    original, edited, feet, contacts = _clip(clip_dir, JOG)
    fixed = rm.rectify(edited, original, contacts, feet=feet)
    before, after = (
        np.asarray(knee_flexion(m, feet, reference=original)) for m in (original, fixed)
    )
    P = original.global_positions()
    checked = 0
    for i, f in enumerate(feet):
        toe = contacts.mask(f.name) & ~contacts.mask(f.name, "heel")
        straight = toe & (before[:, i] < 2.0)
        a = np.linalg.norm(P[:, f.knee] - P[:, f.hip], axis=-1).mean()
        b = np.linalg.norm(P[:, f.ankle] - P[:, f.knee], axis=-1).mean()
        d = REACH_MARGIN * (a + b)
        reach_bend = 180.0 - np.degrees(np.arccos((a * a + b * b - d * d) / (2 * a * b)))
        if straight.any():
            checked += straight.sum()
            assert after[straight, i].max() <= reach_bend + LIMIT_MARGIN_DEG
    assert checked >= 10  # the jog's left push-off (26 frames)


def _rolled(clip_dir):
    """The jog's first-pass roll of each foot as rectify's plan makes it: (solver, foot,
    unrolled target and toe vector, rolled target and toe vector, roll) for the feet that
    roll."""
    original, edited, feet, contacts = _clip(clip_dir, JOG)
    s = rm._Solver(edited, original, contacts, feet)
    out = []
    for f, target, toe_vec, foot_R, delta, allowance in roll_inputs(s, feet):
        rolled = s.roller.roll(f, target, toe_vec, foot_R, delta, allowance)
        if rolled is not None:
            out.append((s, f, target, toe_vec, rolled.target, rolled.toe_vec, rolled.roll))
    return out


def test_a_rolled_foot_turns_about_its_ankle_off_the_ground(clip_dir):
    # Turning about the toe in the air moved the ankle up and forward (the jog's trailing
    # knee 1-2 cm forward in the first frames after toe-off, where the smoothed roll
    # lasts). Planted on its toe, the toe stays where it is; off the ground the turn moves
    # the ankle only as far as the pivot weight (eased from the toe to the ankle) says, and
    # lifts it only where the turned toe would go into the ground.
    cases = _rolled(clip_dir)
    assert cases
    for s, f, target, toe_vec, rolled, turned, roll in cases:
        plan = s.prep.foot[f.name]
        tol = 1e-9 * s.prep.leg_size
        toe = plan.toe_only & (roll > np.radians(1.0))
        assert toe.any()
        np.testing.assert_allclose((rolled + turned)[toe], (target + toe_vec)[toe], atol=tol)
        air = ~plan.planted & (roll > np.radians(1.0))
        assert air.sum() >= 5
        about_toe = (toe_vec - turned)[air]  # the ankle's move turning about the toe
        moved = (rolled - target)[air]
        pivot = plan.pivot[air, None]
        np.testing.assert_allclose(moved[:, s.horiz], pivot * about_toe[:, s.horiz], atol=tol)
        assert np.all(moved[:, s.up] >= pivot[:, 0] * about_toe[:, s.up] - tol)  # lift only
        cm = s.contacts.scale_to_cm
        spared = np.linalg.norm(about_toe[:, s.horiz], axis=1) - np.linalg.norm(
            moved[:, s.horiz], axis=1
        )
        assert spared.max() * cm >= 1.0


def test_pivot_weights_ease_from_the_true_stance_edges_at_any_frame_rate():
    # 1 on planted frames, eased to 0 in the air over the roll's own smoothing; read from
    # the stances' true edges, a 24 fps clip's weights are the 120 fps ones at its frames.
    seconds = 3.5
    stances = [(0.40, 0.93), (2.01, 2.6)]  # seconds, a toe-off between 24 fps frames

    def weights(fps):
        n = round(seconds * fps) + 1
        t = np.arange(n) / fps
        planted = np.zeros(n, dtype=bool)
        edges = []
        for a, b in stances:
            on = np.flatnonzero((t >= a) & (t <= b))
            planted[on] = True
            edges.append((a * fps, b * fps))
        return t, planted, roll_module._pivot_weights(planted, np.array(edges), fps)

    t120, planted120, w120 = weights(GRID_HZ)
    assert np.all(w120[planted120] == 1.0)
    assert np.all((w120 >= 0.0) & (w120 <= 1.0))
    # off the ground it falls, to half within the roll's time constant after the toe-off
    # and to a few percent within four (the next stance 1.08 s away)
    after = [w120[np.argmin(np.abs(t120 - 0.93 - k * rows.EASE_S))] for k in (0, 1, 4)]
    assert after[0] > 0.95 and after[1] < 0.5 and after[2] < 0.05
    assert np.all(np.diff(w120[(t120 > 0.93) & (t120 < 0.93 + 3 * rows.EASE_S)]) < 0)
    for fps in (24.0, 30.0, 60.0):
        t, planted, w = weights(fps)
        assert np.all(w[planted] == 1.0)
        np.testing.assert_allclose(w, np.interp(t, t120, w120), atol=0.02)
