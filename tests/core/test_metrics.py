import numpy as np
import pytest

import eqapp
from eqapp.core.feet.metrics import foot_metrics

from ._rectify_clips import load, long_steps

KEYS = {
    "slide_mean_cm",
    "slide_p95_cm",
    "penetration_max_mm",
    "penetration_mean_mm",
    "float_mean_mm",
    "skate_ratio",
    "jitter_cm",
    "bone_length_change",
    "root_travel_cm",
    "contact_frames",
    "frames",
}


def test_keys_and_units():
    m = load("cmu_02_01_walk")
    out = foot_metrics(m)
    assert set(out) >= KEYS
    assert out["frames"] == pytest.approx(m.duration * 30, abs=2)
    assert 300 < out["root_travel_cm"] < 400  # ~3.3 m in 2.9 s
    assert 0 < out["slide_mean_cm"] < 1 and 0 <= out["skate_ratio"] <= 1
    assert eqapp.foot_metrics is foot_metrics


def test_reference_adds_deviation():
    m = load("cmu_02_01_walk")
    same = foot_metrics(m, reference=m)
    assert same["deviation_cm"] == 0 and same["root_travel_cm"] == same["reference_root_travel_cm"]
    edited = foot_metrics(long_steps("cmu_02_01_walk"), reference=m)
    assert edited["deviation_legs_cm"] > 1 and edited["deviation_upper_cm"] < 1e-6
    assert edited["slide_mean_cm"] > same["slide_mean_cm"]


def test_measured_at_30_fps_whatever_the_rate():
    m = load("cmu_02_01_walk")
    m30 = m.with_channels(m.channels[::4], frame_time=m.frame_time * 4)
    a, b = foot_metrics(m), foot_metrics(m30)
    assert b["root_travel_cm"] == pytest.approx(a["root_travel_cm"], rel=0.02)
    assert b["slide_mean_cm"] == pytest.approx(a["slide_mean_cm"], rel=0.3)
    assert b["jitter_cm"] == pytest.approx(a["jitter_cm"], rel=0.3)


def test_penetration_counts_a_sunken_clip():
    m = load("cmu_02_01_walk")
    ch = np.array(m.channels)
    ch[:, 1] -= 1.0 / eqapp.guess_units(m).scale_to_cm  # 1 cm down
    out = foot_metrics(m.with_channels(ch), reference=m)
    assert out["penetration_max_mm"] >= 10 - 1e-6


def test_posture_metrics_of_the_large_step_edit():
    from eqapp.core.feet.metrics import posture_metrics

    original = load("cmu_02_01_walk")
    same = posture_metrics(original, original)
    assert same == {
        "pelvis_drop_cm": 0.0,
        "knee_past_range_deg": 0.0,
        "knee_swing_ratio": 1.0,
        "stride_swing_ratio": 1.0,
        "stride_step_ratio": 1.0,
    }
    edited = posture_metrics(long_steps("cmu_02_01_walk"), original)
    assert 1.4 < edited["knee_swing_ratio"] < 1.6  # gain 1.5 on the knees' approximation
    assert 1.4 < edited["stride_swing_ratio"] < 1.6
    assert 1.4 < edited["stride_step_ratio"] < 1.6  # the ankles: longer steps
    assert edited["knee_past_range_deg"] > 5  # the edit hyperextends the knees
    assert edited["pelvis_drop_cm"] == 0.0  # the edit leaves the root alone


def test_travel_is_the_pelvis_not_a_static_helper_root():
    from tests.zoo.rigs import build_rig, canonical

    rig = build_rig("cmu_02_01_walk", "unreal_z_cm")  # a still "root" above the pelvis
    travel = foot_metrics(rig.motion)["root_travel_cm"]
    assert travel > 100
    assert travel == pytest.approx(foot_metrics(canonical("cmu_02_01_walk"))["root_travel_cm"])


@pytest.mark.parametrize("fps", [24.0, 30.0, 120.0])
def test_a_foot_still_on_its_contact_frames_does_not_slide_at_any_rate(fps):
    """A foot held exactly still on its planted frames, then carried off: 0 slide at every
    rate. At 24 fps the 30 fps samples fall between frames, and the one half a frame after
    the contact's last (its nearest frame planted) blended in the first moving frame: a
    still foot slid."""
    from eqapp.core.feet.contacts import Contacts, detect_contacts

    walk = load("cmu_02_01_walk")
    n, planted = int(fps), int(fps) // 2  # 1 s: standing still for 0.5 s, then moving
    ch = np.repeat(np.array(walk.channels[10:11]), n, axis=0)
    ch[planted:, 2] += np.arange(1, n - planted + 1) * 100.0 / fps  # 1 m/s along z
    motion = walk.with_channels(ch, frame_time=1.0 / fps)
    like = detect_contacts(walk.with_channels(np.repeat(ch[:1], n, axis=0)))
    contacts = Contacts.from_list(motion, [{"foot": "left", "start": 0, "end": planted - 1}], like)
    out = foot_metrics(motion, contacts=contacts)
    assert out["slide_mean_cm"] == pytest.approx(0.0, abs=1e-9)
    assert out["contact_frames"] > 0
