"""The corpus table: every clip of tests/data and every zoo rig — roles, unit, up axis,
contacts, and the large-step edit ("Longer steps") before/after the existing rectify.

Run by hand: ``python tests/bench/bench_corpus.py [--no-edit]``; prints markdown. Zoo rows
also say whether unit, up, roles and contact frames agree with the canonical clip.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from eqapp.core.feet.contacts import detect_contacts  # noqa: E402
from eqapp.core.feet.metrics import foot_metrics, posture_metrics  # noqa: E402
from eqapp.core.motion.bvh import load_bvh  # noqa: E402
from eqapp.core.motion.roles import find_roles  # noqa: E402
from eqapp.core.motion.units import guess_units  # noqa: E402
from tests.core._clips import without_tpose  # noqa: E402
from tests.zoo import compare  # noqa: E402
from tests.zoo.rigs import CLIPS, zoo_rigs  # noqa: E402

DATA = ROOT / "tests" / "data"
EDIT_CELLS = 9
HEAD = (
    "| clip | roles | unit | up | contacts L/R (frames) | slide cm/fr | pen. mm | float mm "
    "| pelvis drop cm | knee past range ° | knee swing × | stride swing × | step × | travel × "
    "| zoo check |"
)


def trimmed(motion):
    """cgspeed's CMU files open on a T-pose frame: dropped, as the tests do."""
    return without_tpose(motion)


def describe(motion) -> list[str]:
    roles = find_roles(motion)
    units = guess_units(motion)
    sign = "-" if units.up_sign < 0 else "+"
    found = f"{roles.found_by}: {len(roles.feet)} legs, {len(roles.arms)} arms"
    try:
        c = detect_contacts(motion)
        counts = "/".join(f"{len(c.intervals(f))} ({int(c.mask(f).sum())})" for f in c.feet)
    except ValueError as exc:
        counts = f"none: {str(exc)[:30]}"
    return [found, units.unit, f"{sign}{units.up_axis}", counts]


def edit_cells(motion) -> list[str]:
    """before → after of the large-step edit, with the existing rectify."""
    try:
        edited = compare.long_steps(motion)
        fixed = compare.repaired(motion)
    except ValueError as exc:
        return [f"({str(exc)[:40]})"] + [""] * (EDIT_CELLS - 1)
    before, after = foot_metrics(edited, motion), foot_metrics(fixed, motion)
    pb, pa = posture_metrics(edited, motion), posture_metrics(fixed, motion)
    travel = before["reference_root_travel_cm"] or 1.0
    pairs = (
        (before["slide_mean_cm"], after["slide_mean_cm"], "{:.3f}"),
        (before["penetration_max_mm"], after["penetration_max_mm"], "{:.1f}"),
        (before["float_mean_mm"], after["float_mean_mm"], "{:.1f}"),
        (pb["pelvis_drop_cm"], pa["pelvis_drop_cm"], "{:.1f}"),
        (pb["knee_past_range_deg"], pa["knee_past_range_deg"], "{:.1f}"),
        (pb["knee_swing_ratio"], pa["knee_swing_ratio"], "{:.2f}"),
        (pb["stride_swing_ratio"], pa["stride_swing_ratio"], "{:.2f}"),
        (pb["stride_step_ratio"], pa["stride_step_ratio"], "{:.2f}"),
        (before["root_travel_cm"] / travel, after["root_travel_cm"] / travel, "{:.2f}"),
    )
    return [f"{fmt.format(b)} → {fmt.format(a)}" for b, a, fmt in pairs]


def zoo_check(rig) -> str:
    problems = compare.unit_problems(rig) + compare.role_problems(rig)
    offset = compare.contact_offset_frames(rig)
    if offset > 1.0 + 1e-9:
        problems.append(f"contacts off by {offset:.1f} frames")
    return "; ".join(problems) or f"ok (contacts within {offset:.2f} frame)"


def main(edit: bool = True) -> None:
    start = time.perf_counter()
    print("edit: preset 'Longer steps' (gain 1.5 on band A of thighs and knees), then")
    print("rectify (fast) against the original; metrics at 30 fps; before → after\n")
    print(HEAD)
    print("|" + "---|" * (HEAD.count("|") - 1))
    for path in sorted(DATA.glob("*.bvh")):
        motion = trimmed(load_bvh(path))
        cells = describe(motion) + (edit_cells(motion) if edit else [""] * EDIT_CELLS) + [""]
        print(f"| {path.stem} | " + " | ".join(cells) + " |")
    for clip in CLIPS:
        for rig in zoo_rigs(clip):
            cells = describe(rig.motion) + (edit_cells(rig.motion) if edit else [""] * EDIT_CELLS)
            print(f"| zoo {rig.name} | " + " | ".join([*cells, zoo_check(rig)]) + " |")
    print(f"\n({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main(edit="--no-edit" not in sys.argv)
