"""Unit and up-axis guesses from the rest skeleton, overrides, placement warnings."""

from __future__ import annotations

import numpy as np
import pytest

import eqapp
from eqapp.core.motion.bvh import parse_bvh
from eqapp.core.motion.units import UNIT_SCALES, guess_units, unit_warnings


def expected_unit(clip_name: str) -> str:
    if clip_name.endswith("_scaled_m"):
        return "m"
    return "cmu" if clip_name.startswith("cmu_") else "cm"


def test_real_clip_unit_and_up(clip_path, clip_name):
    m = eqapp.load_bvh(clip_path)
    u = guess_units(m)
    assert u.unit == expected_unit(clip_name)
    assert u.up_axis == "y"
    assert u.guessed
    assert u.scale_to_cm == UNIT_SCALES[u.unit]
    assert 130 < u.height * u.scale_to_cm < 190  # a person, in centimetres
    assert unit_warnings(m, u) == []


def figure(height: float, up: str = "y", root_height: float | None = None) -> str:
    """A T-posed figure `height` tall standing on 0, with its up axis along `up`."""

    def vec(side: float = 0.0, vertical: float = 0.0, forward: float = 0.0) -> str:
        v = [side, vertical, forward] if up == "y" else [side, -forward, vertical]
        return " ".join(f"{x * height:.6g}" for x in v)

    hips = 0.5 if root_height is None else root_height
    pos = vec(vertical=hips).split()
    lines = f"""HIERARCHY
ROOT Hips
{{
OFFSET {vec(vertical=0.5)}
CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
JOINT Spine
{{
OFFSET {vec(vertical=0.2)}
CHANNELS 3 Zrotation Yrotation Xrotation
JOINT Head
{{
OFFSET {vec(vertical=0.2)}
CHANNELS 3 Zrotation Yrotation Xrotation
End Site
{{
OFFSET {vec(vertical=0.1)}
}}
}}
JOINT LeftArm
{{
OFFSET {vec(side=0.1, vertical=0.1)}
CHANNELS 3 Zrotation Yrotation Xrotation
End Site
{{
OFFSET {vec(side=0.35)}
}}
}}
}}
JOINT LeftUpLeg
{{
OFFSET {vec(side=0.1)}
CHANNELS 3 Zrotation Yrotation Xrotation
JOINT LeftLeg
{{
OFFSET {vec(vertical=-0.25)}
CHANNELS 3 Zrotation Yrotation Xrotation
End Site
{{
OFFSET {vec(vertical=-0.25, forward=0.05)}
}}
}}
}}
}}
MOTION
Frames: 2
Frame Time: 0.01
"""
    frame = " ".join(pos + ["0"] * 18)
    return lines + frame + "\n" + frame + "\n"


@pytest.mark.parametrize(
    ("height", "unit"),
    [(1.7, "m"), (170.0, "cm"), (67.0, "inch"), (1700.0, "mm"), (30.0, "cmu")],
)
def test_synthetic_units(height, unit):
    u = guess_units(parse_bvh(figure(height)))
    assert u.unit == unit
    assert u.up_axis == "y"
    assert u.height == pytest.approx(height, rel=1e-6)


def test_synthetic_z_up():
    m = parse_bvh(figure(170.0, up="z"))
    u = guess_units(m)
    assert (u.up_axis, u.up_index, u.unit) == ("z", 2, "cm")
    assert u.height == pytest.approx(170.0, rel=1e-6)


def test_z_up_in_inches():
    u = guess_units(parse_bvh(figure(67.0, up="z")))
    assert (u.up_axis, u.unit) == ("z", "inch")


def test_override_unit_and_up():
    m = parse_bvh(figure(170.0))
    u = guess_units(m, unit="m")
    assert (u.unit, u.scale_to_cm, u.guessed) == ("m", 100.0, False)
    u = guess_units(m, up_axis="Z")
    assert u.up_axis == "z" and not u.guessed
    assert "(set)" in u.describe()
    assert "(guessed)" in guess_units(m).describe()


@pytest.mark.parametrize(
    ("unit", "up"), [("furlong", None), (None, "w"), (None, "--y"), ("CM ", None)]
)
def test_bad_override_raises(unit, up):
    m = parse_bvh(figure(170.0))
    with pytest.raises(ValueError, match=r"unknown (unit|up axis)"):
        guess_units(m, unit=unit, up_axis=up)


def test_figure_far_below_the_ground_warns():
    m = parse_bvh(figure(170.0, root_height=-1.0))
    u = guess_units(m)
    warnings = unit_warnings(m, u)
    assert len(warnings) == 1
    assert "cm below the ground" in warnings[0]


def test_unusual_height_warns():
    m = parse_bvh(figure(8.0))  # between m and CMU: an odd figure
    u = guess_units(m)
    warnings = unit_warnings(m, u)
    assert any("unusual for a person" in w for w in warnings)
    assert np.isfinite(u.scale_to_cm)


def _turned(motion, W):
    """The clip with its whole world turned by W (3, 3): an upside-down or X-up capture."""
    from tests.zoo.rigs import Build

    b = Build.of(motion)
    b.R[:, 0] = W @ b.R[:, 0]
    b.T[:, 0] = b.T[:, 0] @ W.T
    return b.motion()


@pytest.mark.parametrize(
    ("axis", "degrees", "up", "sign"),
    [("x", 180, "y", -1), ("z", -90, "x", 1), ("z", 90, "x", -1), ("x", -90, "z", -1)],
)
def test_up_from_the_motion_any_axis_any_sign(axis, degrees, up, sign):
    from scipy.spatial.transform import Rotation

    from eqapp.core.feet.contacts import detect_contacts
    from tests.conftest import CLIP_DIR

    walk = eqapp.load_bvh(CLIP_DIR / "cmu_02_01_walk.bvh")
    walk = walk.with_channels(walk.channels[1:])
    turned = _turned(walk, Rotation.from_euler(axis, degrees, degrees=True).as_matrix())
    u = guess_units(turned)
    assert (u.up_axis, u.up_sign, u.unit) == (up, sign, "cmu")
    a, b = detect_contacts(walk), detect_contacts(turned)
    for foot in a.feet:
        assert a.intervals(foot) == b.intervals(foot)


@pytest.mark.parametrize("up", ["x", "y", "z"])
@pytest.mark.parametrize("sign", [1, -1])
def test_display_frame_puts_any_up_on_plus_y(up, sign):
    from eqapp.core.document.display import from_display_frame, to_display_frame
    from eqapp.core.motion.units import Units

    units = Units("cm", up, 1.0, 170.0, up_sign=sign)
    point = np.zeros(3)
    point["xyz".index(up)] = sign * 10.0  # 10 above a ground at 2
    shown = to_display_frame(point, units, ground=2.0)
    assert shown == pytest.approx([0.0, 8.0, 0.0])
    assert from_display_frame(shown, units, ground=2.0) == pytest.approx(point)
