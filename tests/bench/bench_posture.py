"""Rectification targets of issue #10 per clip: unedited deviation, and the large-step edit
("A" x 1.5 on thighs and knees) repaired — slide, penetration, pelvis drop, knees past the
original's range, knee swing and travel against the original — for fast and optimize mode.

Run by hand: ``python tests/bench/bench_posture.py [--no-limits]``.
"""

from __future__ import annotations

import inspect
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "core"))

import _rectify_clips as clips
from _clips import load_clip

from eqapp.core.feet.contacts import detect_contacts
from eqapp.core.feet.metrics import foot_metrics
from eqapp.core.feet.posture import (
    knee_flexion,
    knee_past_range,
    knee_swing,
    pelvis_drop,
    stride_swing_ratio,
    travel_direction,
)
from eqapp.core.feet.rectify import find_feet, rectify
from eqapp.core.motion.units import guess_units

CLIPS = clips.GAITS
HEADER = (
    f"{'clip':<22}{'mode':<9}{'dev':>6}{'dev99':>7}{'slide':>7}{'pen':>6}"
    f"{'drop':>6}{'past':>6}{'back%':>6}{'swing':>7}{'stride':>7}{'step':>6}{'travel':>7}"
)


def deviation(a, b, cm: float) -> tuple[float, float]:
    """Mean and 99th percentile (cm) of joint world-position distances between two clips."""
    d = np.linalg.norm(a.global_positions() - b.global_positions(), axis=-1) * cm
    return float(d.mean()), float(np.percentile(d, 99))


def row(name: str, mode: str, original, edited, limits: bool) -> str:
    units = guess_units(original)
    feet = find_feet(original.skeleton)
    contacts = detect_contacts(original, feet, units)
    kwargs = {"limits": limits} if "limits" in inspect.signature(rectify).parameters else {}
    same = rectify(original, original, contacts, mode=mode, feet=feet, **kwargs)
    fixed = rectify(edited, original, contacts, mode=mode, feet=feet, **kwargs)
    dev, dev99 = deviation(same, original, units.scale_to_cm)
    m = foot_metrics(fixed, reference=original, contacts=contacts, feet=feet)
    past = knee_past_range(fixed, original, feet)
    back = knee_flexion(fixed, feet, reference=original) < 0
    direction = travel_direction(original, units.up_index)
    swing = knee_swing(fixed, feet, direction) / knee_swing(original, feet, direction)
    stride = stride_swing_ratio(fixed, original, feet, contacts)
    step = stride_swing_ratio(fixed, original, feet, contacts, part=2)
    travel = m["root_travel_cm"] / m["reference_root_travel_cm"]
    return (
        f"{name[:21]:<22}{mode:<9}{dev:6.2f}{dev99:7.2f}{m['slide_mean_cm']:7.3f}"
        f"{m['penetration_max_mm']:6.1f}{pelvis_drop(edited, fixed):6.1f}{past.max():6.1f}"
        f"{100 * back.mean():6.1f}{swing:7.2f}{stride:7.2f}{step:6.2f}{travel:7.2f}"
    )


def edited_row(name: str, original, edited) -> str:
    units = guess_units(original)
    feet = find_feet(original.skeleton)
    direction = travel_direction(original, units.up_index)
    past = knee_past_range(edited, original, feet)
    back = knee_flexion(edited, feet, reference=original) < 0
    swing = knee_swing(edited, feet, direction) / knee_swing(original, feet, direction)
    contacts = detect_contacts(original, feet, units)
    stride = stride_swing_ratio(edited, original, feet, contacts)
    step = stride_swing_ratio(edited, original, feet, contacts, part=2)
    m = foot_metrics(edited, reference=original, feet=feet)
    travel = m["root_travel_cm"] / m["reference_root_travel_cm"]
    return (
        f"{name[:21]:<22}{'edited':<9}{'':>6}{'':>7}{m['slide_mean_cm']:7.3f}"
        f"{m['penetration_max_mm']:6.1f}{'':>6}{past.max():6.1f}{100 * back.mean():6.1f}"
        f"{swing:7.2f}{stride:7.2f}{step:6.2f}{travel:7.2f}"
    )


def main(limits: bool = True) -> None:
    print(
        "dev/dev99: rectify of the UNEDITED clip, cm from its input (mean, 99th pct); the rest "
        "on the large-step edit repaired: slide cm/frame on contacts (30 fps), pen max mm, "
        "drop = pelvis lowered cm (mean), past = knees past the original's own flexion range "
        "(max deg), back% = frames x legs past straight, swing (whole clip, along the travel), "
        "stride (the knees per stride, along the body's heading), step (the ankles likewise) "
        "and travel / the original's"
    )
    print(f"joint limits {'on' if limits else 'off'}\n")
    print(HEADER)
    for name in CLIPS:
        original = load_clip(clips.clip_dir(), name)
        import eqapp

        edited = eqapp.Equalizer(original).apply(clips.gains_for(original))
        print(edited_row(name, original, edited))
        for mode in ("fast", "optimize"):
            print(row(name, mode, original, edited, limits))


if __name__ == "__main__":
    main(limits="--no-limits" not in sys.argv)
