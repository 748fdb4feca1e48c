"""Compare what eqapp finds on a zoo rig with what it finds on the canonical clip.

Shared by tests/zoo/test_invariance.py and tests/bench/bench_corpus.py.
"""

from __future__ import annotations

import numpy as np

from eqapp.core.document.presets import builtin_presets, resolve_preset
from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.feet.contacts import detect_contacts, mask_intervals
from eqapp.core.feet.rectify import rectify
from eqapp.core.motion.motion import Motion
from eqapp.core.motion.roles import find_roles
from eqapp.core.motion.units import UNIT_SCALES, guess_units

from .rigs import ZooRig, build_rig, canonical


def unit_problems(rig: ZooRig) -> list[str]:
    """Unit within 10 % of the truth and the up axis right, or what is wrong."""
    u = guess_units(rig.motion)
    out = []
    if abs(u.scale_to_cm / UNIT_SCALES[rig.unit] - 1.0) > 0.10:
        out.append(f"unit {u.unit} ({u.scale_to_cm:.4g} cm), truth {rig.unit}")
    if (u.up_axis, u.up_sign) != (rig.up, 1):
        out.append(f"up {'-' if u.up_sign < 0 else '+'}{u.up_axis}, truth +{rig.up}")
    return out


def role_problems(rig: ZooRig) -> list[str]:
    """Every leg and arm role on the zoo rig is the canonical clip's joint (or its toe
    point, where the toe became digits), and the pelvis is the canonical pelvis."""
    canon = find_roles(canonical(rig.clip))
    found = find_roles(rig.motion)
    back = {j: s for j, s in enumerate(rig.source)}
    out = []
    if len(found.feet) != len(canon.feet):
        return [f"{len(found.feet)} feet, canonical {len(canon.feet)}"]
    for a, b in zip(found.feet, canon.feet, strict=True):
        got = tuple(back[j] for j in (a.hip, a.knee, a.ankle))
        if a.name != b.name or got != (b.hip, b.knee, b.ankle):
            out.append(f"{a.name} leg {got}, canonical {b.name} {(b.hip, b.knee, b.ankle)}")
    if len(found.arms) != len(canon.arms):
        out.append(f"{len(found.arms)} arms, canonical {len(canon.arms)}")
    for a, b in zip(found.arms, canon.arms, strict=False):
        got = tuple(back[j] for j in (a.shoulder, a.elbow, a.wrist))
        if a.name != b.name or got != (b.shoulder, b.elbow, b.wrist):
            out.append(f"{a.name} arm {got}, canonical {(b.shoulder, b.elbow, b.wrist)}")
    if found.pelvis is None or back[found.pelvis] != canon.pelvis:
        out.append("pelvis")
    out += _toe_problems(rig, found.feet, canon.feet)
    return out


def _toe_problems(rig: ZooRig, feet, canon_feet) -> list[str]:
    m, c = rig.motion, canonical(rig.clip)
    if m.n_frames != c.n_frames:
        return []
    out = []
    for f, g in zip(feet, canon_feet, strict=True):
        tip = f.toe_position(m.global_positions(), m.global_matrices())
        tip = (tip / rig.scale) @ rig.world
        ref = g.toe_position(c.global_positions(), c.global_matrices())
        if np.abs(tip - ref).max() > 1e-6 * np.abs(ref).max():
            out.append(f"{f.name} toe point moved")
    return out


def contact_times(motion: Motion) -> dict[str, list[tuple[float, float]]]:
    """{foot: [(start s, end s), ...]} of the automatic contacts."""
    c = detect_contacts(motion)
    return {
        foot: [(s / motion.fps, e / motion.fps) for s, e in mask_intervals(c.mask(foot))]
        for foot in c.feet
    }


def contact_offset_frames(rig: ZooRig) -> float:
    """Largest start/end difference between the rig's and the canonical contacts, in frames
    of the coarser of the two rates (inf when the number of contacts differs)."""
    canon = canonical(rig.clip)
    mine, theirs = contact_times(rig.motion), contact_times(canon)
    frame = 1.0 / min(rig.motion.fps, canon.fps)
    worst = 0.0
    for foot, intervals in theirs.items():
        other = mine.get(foot, [])
        if len(other) != len(intervals):
            return float("inf")
        for (s, e), (s2, e2) in zip(intervals, other, strict=True):
            worst = max(worst, abs(s - s2) / frame, abs(e - e2) / frame)
    return worst


def long_steps(motion: Motion, preset_name: str = "Longer steps") -> Motion:
    """The "Longer steps" preset (or another built-in) applied through the equalizer."""
    eq = Equalizer(motion)
    preset = next(p for p in builtin_presets() if p.name == preset_name)
    return eq.apply(resolve_preset(preset, motion.skeleton, list(eq.bands)))


def repaired(motion: Motion) -> Motion:
    """Longer steps, then rectify against the original."""
    return rectify(long_steps(motion), reference=motion)


def rectified_pair(rig: ZooRig, preset_name: str = "Longer steps") -> tuple[Motion, Motion]:
    """(rig's, canonical's) rectify of the canonical "Longer steps" (or another preset's)
    edit, the edit itself re-expressed in the rig: rectify alone, whatever the equalizer
    does with the rig."""
    canon = canonical(rig.clip)
    edited = long_steps(canon, preset_name)
    recipe = rig.name.split("/", 1)[1]
    mine = rectify(build_rig(rig.clip, recipe, edited).motion, reference=rig.motion)
    return mine, rectify(edited, reference=canon)


def position_error(rig: ZooRig, out: Motion, canon_out: Motion) -> float:
    """Largest distance between the rig's output joints (back in canonical units and world)
    and the canonical output's, over the body height."""
    src = [(j, s) for j, s in enumerate(rig.source) if s is not None]
    mine = out.global_positions()[:, [j for j, _ in src]] / rig.scale @ rig.world
    theirs = canon_out.global_positions()[:, [s for _, s in src]]
    height = guess_units(canonical(rig.clip)).height
    return float(np.abs(mine - theirs).max() / height)
