"""Rectify on clips that stand, sway and turn on the spot (issue #10): the large-step edit
moves planted feet there, and that is a change of pose, not travel."""

import numpy as np
import pytest

from eqapp.core.document.presets import builtin_presets, resolve_preset
from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.feet.contacts import detect_contacts
from eqapp.core.feet.metrics import foot_metrics
from eqapp.core.feet.posture import LIMIT_MARGIN_DEG, knee_past_range
from eqapp.core.feet.rectify import rectify
from eqapp.core.motion.roles import find_roles
from eqapp.core.motion.units import guess_units

from ._rectify_clips import load


@pytest.fixture(
    scope="module", params=["optitrack_arena_louise_long", "perception_neuron_milad_idle"]
)
def repaired(request):
    """(original, "Longer steps" edit, its repair with joint limits on, contacts)."""
    motion = load(request.param)
    eq = Equalizer(motion)
    preset = next(p for p in builtin_presets() if p.name == "Longer steps")
    edited = eq.apply(resolve_preset(preset, motion.skeleton, list(eq.bands)))
    contacts = detect_contacts(motion)
    return motion, edited, rectify(edited, reference=motion, contacts=contacts), contacts


def _root_offset(motion, edited, fixed) -> tuple[np.ndarray, float]:
    """(F, 2) the repair's horizontal root offset from the edit, and the leg length."""
    units = guess_units(motion)
    horiz = [a for a in range(3) if a != units.up_index]
    off = (fixed.global_positions()[:, 0] - edited.global_positions()[:, 0])[:, horiz]
    return off, units.leg_length


def test_root_stays_near_the_edits_path(repaired):
    # The OptiTrack clip turns 230 degrees on the spot with feet the edit put 27 cm
    # forward: the sweep went into the root, 79 cm off the edit's path (now 17).
    motion, edited, fixed, _ = repaired
    off, leg = _root_offset(motion, edited, fixed)
    assert np.linalg.norm(off, axis=-1).max() < 0.25 * leg


def test_root_comes_to_rest_after_the_last_contact(repaired):
    # 22 s without a contact after the OptiTrack clip's last stance: the smooth root solve
    # carried on at its last speed, 66 cm (now 1.6).
    motion, edited, fixed, contacts = repaired
    off, leg = _root_offset(motion, edited, fixed)
    last = max(e for f in contacts.feet for _, e in contacts.intervals(f))
    assert np.linalg.norm(off[last:] - off[last], axis=-1).max() < 0.05 * leg


def test_planted_feet_stay_planted_with_joint_limits(repaired):
    # The idle clip slid 0.143 cm/frame with limits on (0.000 off): the root travelled the
    # edit's stance change (0.025 once it did not), and the drop that let the farther
    # leg reach folded the nearer knee past its range; now the body shifts toward the
    # farther foot, and the feet stay as planted as without limits, the knees in range.
    motion, edited, fixed, contacts = repaired
    loose = rectify(edited, reference=motion, contacts=contacts, limits=False)
    slide = foot_metrics(fixed, reference=motion, contacts=contacts)["slide_mean_cm"]
    free = foot_metrics(loose, reference=motion, contacts=contacts)["slide_mean_cm"]
    assert slide <= 0.05 and slide <= free + 0.005
    feet = find_roles(motion).feet
    assert knee_past_range(fixed, motion, feet).max() <= LIMIT_MARGIN_DEG + 1e-6
