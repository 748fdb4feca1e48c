"""Two clips' joints matched for mixing (blend, texture): by name, else by skeleton role.

An animator's library mixes exporters: CMU's ``LeftUpLeg`` is Unreal's ``thigh_l`` and
MakeHuman's ``lhip``; two CMU clips may name their fingers differently. :func:`matched` puts the
other clip on the reference's joint names where the two share a joint — the same name, or the
same role (:func:`eqapp.core.motion.roles.find_roles`: pelvis, spine, neck, head, and per side
thigh, knee, ankle, toe, collar, shoulder, elbow, wrist) — and its translations in the
reference's unit, so the signal maps match them by name. A joint the other clip lacks keeps the
reference's own motion (the mixes give it the reference's signals). A name is no match where
the roles say otherwise (Unreal's still helper ``root`` is not MakeHuman's ``root``, its pelvis;
Perception Neuron's ``Spine1`` is CMU's ``Spine``). Rigs whose rotations mean other things
(rest poses lying down or along local +Y, Z-up) are carried onto the reference's skeleton by
:mod:`.retarget`, which uses these matches.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..motion.motion import Motion
from ..motion.roles import find_roles
from ..motion.units import guess_units


def role_joints(motion: Motion) -> dict[str, int]:
    """Role ("pelvis", "spine0"…, "spine-1" the top, "neck", "head", "left.thigh"…) → joint."""
    roles = find_roles(motion)
    out: dict[str, int] = {}
    for role in ("pelvis", "neck", "head"):
        j = getattr(roles, role)
        if j is not None:
            out[role] = int(j)
    spine = list(roles.spine)
    for i, j in enumerate(spine):  # by place from the pelvis, and the top one as the top
        out[f"spine{i}"] = int(j)
    if spine:
        out["spine-1"] = int(spine[-1])
    for f in roles.feet:
        out |= {f"{f.name}.thigh": f.hip, f"{f.name}.knee": f.knee, f"{f.name}.ankle": f.ankle}
        if f.toe_joint != f.ankle:
            out[f"{f.name}.toe"] = f.toe_joint
    for a in roles.arms:
        out |= {f"{a.name}.shoulder": a.shoulder, f"{a.name}.elbow": a.elbow}
        out[f"{a.name}.wrist"] = a.wrist
        if a.collar is not None:
            out[f"{a.name}.collar"] = a.collar
    return {k: int(v) for k, v in out.items()}


def joint_matches(reference: Motion, other: Motion) -> dict[int, int]:
    """Reference joint → ``other``'s joint: the same name first, then the same role. A name
    both use for joints of different roles is no match (Unreal's still helper "root" is not
    MakeHuman's "root", its pelvis)."""
    ours, theirs = role_joints(reference), role_joints(other)
    spine = _spine_length(ours) == _spine_length(theirs)  # then spine1 is spine1 in both
    parts = _body_parts(ours, spine), _body_parts(theirs, spine)
    names = {n: j for j, n in enumerate(other.skeleton.names)}
    out = {}
    for j, n in enumerate(reference.skeleton.names):
        k = names.get(n)
        if k is not None and _roles_agree(j, k, *parts):
            out[j] = k
    used = set(out.values())
    for role, j in ours.items():
        k = theirs.get(role)
        if k is not None and j not in out and k not in used:
            out[j], used = k, used | {k}
    return out


#: the roles that name one joint of a body (the spine's are counted from the pelvis, so they
#: shift between rigs with more or fewer spine joints)
BODY_PARTS = ("pelvis", "thigh", "knee", "ankle", "toe", "collar", "shoulder", "elbow", "wrist")


def _body_parts(roles: dict[str, int], spine: bool) -> dict[str, int] | None:
    """The roles of :data:`BODY_PARTS` (and the spine's, when ``spine``), or None when they
    are not to be trusted: one joint found as two parts (a clip without legs has its arms
    found as legs)."""
    parts = {r: j for r, j in roles.items() if r.split(".")[-1] in BODY_PARTS}
    if len(set(parts.values())) != len(parts):
        return None
    return parts | ({r: j for r, j in roles.items() if r.startswith("spine")} if spine else {})


def _spine_length(roles: dict[str, int]) -> int:
    return sum(1 for r in roles if r.startswith("spine") and r != "spine-1")


def _roles_agree(j: int, k: int, ours: dict | None, theirs: dict | None) -> bool:
    """Whether reference joint ``j`` and the other clip's same-named ``k`` may be one joint:
    not when one is a body part the other clip has as another joint, and the same-named
    one is not (Unreal's still helper "root" is not MakeHuman's "root", its pelvis)."""
    if ours is None or theirs is None:
        return True
    return _not_elsewhere(j, k, ours, theirs) and _not_elsewhere(k, j, theirs, ours)


def _not_elsewhere(j: int, k: int, ours: dict[str, int], theirs: dict[str, int]) -> bool:
    mine = [r for r, i in ours.items() if i == j and r in theirs]
    return not mine or any(theirs[r] == k for r in mine)


def matched(
    reference: Motion, other: Motion, what: str = "blend", needed: Sequence[int] | None = None
) -> Motion:
    """``other`` with the joints it shares with ``reference`` named as there, its position
    channels and offsets in the reference's unit (``other`` itself when nothing changes).

    ``needed``: reference joints the other clip must have (default: the pelvis, both legs and
    the spine the reference has); raises ValueError in one line naming both clips otherwise.
    """
    matches = joint_matches(reference, other)
    check_shared(reference, other, matches, what, needed)
    ratio = guess_units(other).scale_to_cm / guess_units(reference).scale_to_cm
    names = list(other.skeleton.names)
    ours = set(reference.skeleton.names)
    for j, k in matches.items():
        names[k] = reference.skeleton.names[j]
    renamed = {names[k] for k in matches.values()}
    for k, n in enumerate(names):  # a joint left unmatched never takes a matched one's name
        if k not in matches.values() and n in ours | renamed:
            names[k] = f"{n} ({Path(str(other.source or 'other')).stem})"
    if tuple(names) == other.skeleton.names and abs(ratio - 1.0) < 1e-9:
        return other
    sk = replace(other.skeleton, names=tuple(names), offsets=other.skeleton.offsets * ratio)
    channels = np.array(other.channels)
    for columns in other.skeleton.position_columns:
        for column in columns.values():
            channels[:, column] *= ratio
    return Motion(sk, other.frame_time, channels, source=other.source)


def check_shared(reference, other, matches, what, needed) -> None:
    if needed is None:
        needed = _body(reference)
    missing = [reference.skeleton.names[j] for j in needed if j not in matches]
    if missing:
        shown = ", ".join(missing[:6]) + (f" … ({len(missing)} in all)" if len(missing) > 6 else "")
        raise ValueError(
            f"{what}: {clip_name(other)} shares too little with {clip_name(reference)}: "
            f"no joint matches {shown} (by name or by role)"
        )


def _body(reference: Motion) -> list[int]:
    """The joints a mix needs the other clip to have: the pelvis, legs and spine found."""
    roles = role_joints(reference)
    keys = ("pelvis", "spine0", "spine-1")
    legs = [k for k in roles if k.split(".")[-1] in ("thigh", "knee", "ankle")]
    joints = sorted({roles[k] for k in (*keys, *legs) if k in roles})
    return joints or list(range(reference.skeleton.n_joints))  # no roles: every joint


def clip_name(motion: Motion) -> str:
    return Path(str(motion.source)).name if motion.source else "a clip without a file"
