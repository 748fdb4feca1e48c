"""Rectification before/after table on the real walks and the jog, and fast/optimize timings.

Run by hand: ``python tests/bench/bench_rectify.py``.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "core"))

import _rectify_clips as clips

from eqapp.core.feet.metrics import foot_metrics
from eqapp.core.feet.rectify import rectify, solve_rectify

COLUMNS = (
    ("slide_mean_cm", "slide", "{:.3f}"),
    ("slide_p95_cm", "p95", "{:.3f}"),
    ("penetration_max_mm", "pen.max", "{:.1f}"),
    ("float_mean_mm", "float", "{:.1f}"),
    ("skate_ratio", "skate", "{:.3f}"),
    ("jitter_cm", "jitter", "{:.3f}"),
    ("deviation_upper_cm", "dev.up", "{:.2f}"),
    ("deviation_legs_cm", "dev.legs", "{:.2f}"),
    ("root_height_change_cm", "root.dy", "{:.2f}"),
    ("bone_length_change", "bone", "{:.1e}"),
    ("root_travel_cm", "travel", "{:.0f}"),
    ("reference_root_travel_cm", "orig.trv", "{:.0f}"),
)


def table() -> None:
    edit = "eqapp.Equalizer" if clips.equalizer_available() else "fallback low-pass X scaling"
    print(f"edit: gain 1.5 on band A of thighs and knees ({edit}); metrics at 30 fps\n")
    print(f"{'clip':<26}{'':<7}" + "".join(f"{label:>9}" for _, label, _ in COLUMNS))
    for name in (*clips.WALKS, clips.JOG):
        original = clips.load(name)
        edited = clips.long_steps(name)
        fixed = rectify(edited, reference=original)
        polished = rectify(edited, reference=original, mode="optimize")
        rows = (("orig", original), ("edited", edited), ("rectif", fixed), ("optim", polished))
        for label, motion in rows:
            m = foot_metrics(motion, reference=original)
            cells = "".join(f"{fmt.format(m[key]):>9}" for key, _, fmt in COLUMNS)
            print(f"{name[:25]:<26}{label:<7}{cells}")


def timing(
    name: str, mode: str, repeats: int, warm: bool, cached: bool = True, limits: bool = True
) -> list[float]:
    """Seconds per solve. ``warm``: the edited clip straight from Equalizer.apply, its
    transforms cached, as the window hands it over; else rebuilt from channels (no FK).
    ``cached``: the work that depends only on the reference and its contacts kept between
    calls (as in the window); else redone on every call."""
    import eqapp

    try:
        from eqapp.core.feet import reference as plans  # the reference's cached plans
    except ImportError:  # older code, before rectify was split (for comparison)
        from eqapp.core.feet import rectify as plans
    from eqapp.core.feet.contacts import detect_contacts

    motion = clips.load(name)
    contacts = detect_contacts(motion)  # detected once per clip, like the window does
    eq = eqapp.Equalizer(motion) if warm else None
    edited = clips.fallback_long_steps(motion)
    times = []
    for _ in range(repeats):
        fresh = eq.apply(clips.gains_for(motion)) if warm else edited.with_channels(edited.channels)
        if not cached:
            plans._PREPARED.clear()
        t = time.perf_counter()
        extra = {} if limits else {"limits": False}  # runs on older code too, for comparison
        solve_rectify(fresh, motion, contacts, mode=mode, **extra)
        times.append(time.perf_counter() - t)
    return times


def session_timing(name: str, repeats: int) -> list[float]:
    """Seconds per slider move in the window's document with rectify on (Session, run
    synchronously): the gains of both thighs' band A changed, the equalizer's result
    rectified and its current frame turned into display points, as the window does for every
    move. BLAS is
    limited to one thread for the process, as the window does at start-up."""
    from eqapp.core.document.session import Session
    from eqapp.core.threads import limit_process_threads

    limit_process_threads()
    session = Session(sync=True)
    session.set_state(session.load(clips.clip_dir() / f"{name}.bvh"), saved=True)
    session.set_state(session.with_flags(rectify=True))
    legs = [j for j in clips.gains_for(session.clip) if "Up" in j or "Hip" in j]
    states = [session.with_gains(legs, "A", 1.2 + 0.003 * k) for k in range(repeats + 1)]
    session.set_state(states[0])  # warm-up: the reference's plan is kept from here on
    times = []
    for state in states[1:]:
        t = time.perf_counter()
        session.set_state(state)
        session.result.points[session.frame]  # the one frame the viewport then draws
        times.append(time.perf_counter() - t)
    assert session.result is not None and session.result.rectified
    return times


if __name__ == "__main__":
    table()
    print()
    name = "cmu_01_01_playground_forward_jumps"
    n = clips.load(name).n_frames
    runs = (
        ("fast", 30, True, True, True),
        ("fast", 30, True, True, False),
        ("fast", 15, True, False, True),
        ("fast", 15, False, True, True),
        ("optimize", 3, True, True, True),
    )
    for mode, repeats, warm, cached, limits in runs:
        t = timing(name, mode, repeats, warm, cached, limits)
        how = "edited from Equalizer.apply" if warm else "edited with no cached FK"
        how += "" if cached else ", reference work redone"
        how += "" if limits else ", joint limits off"
        print(
            f"{mode:<9} {name} ({n} frames x 31 joints, {how}): "
            f"median {statistics.median(t) * 1e3:.1f} ms (budget 10 ms)"
        )
    t = session_timing(name, 30)
    print(
        f"window slider move, rectify on (Session: apply + rectify + display points) on {name}: "
        f"median {statistics.median(t) * 1e3:.1f} ms (budget 10 ms)"
    )
