"""Joint groups (spine, legs, arms, left and right) and left/right mirror joints.

Found by names first — CMU (LeftUpLeg, LHipJoint, lhand), Perception Neuron, OptiTrack, Mixamo
(mixamorig:LeftArm), and names like l_hip, Foot_L, hand.R — then by structure: a limb is the
subtree of a sided joint whose parent is not sided; it is a leg when its joints are named like
leg parts or, failing names, when it hangs below the root in the rest pose.
"""

from __future__ import annotations

import re

import numpy as np

from .skeleton import Skeleton

GROUP_NAMES = (
    "all",
    "spine",
    "left leg",
    "right leg",
    "left arm",
    "right arm",
    "legs",
    "arms",
    "thighs",
    "knees",
    "ankles",
)

_LEG_WORDS = re.compile(r"leg|hip|thigh|knee|shin|calf|foot|ankle|toe|heel", re.IGNORECASE)
_ARM_WORDS = re.compile(
    r"arm|shoulder|clavicle|collar|elbow|hand|wrist|finger|thumb|index|middle|ring|pinky",
    re.IGNORECASE,
)
_BODY_WORD = (
    r"(?:up|low|fore)?(?:leg|hip|thigh|knee|shin|calf|foot|ankle|toe|heel|arm|shoulder|clavicle"
    r"|collar|elbow|hand|wrist|finger|thumb|index|middle|ring|pinky|eye|ear|breast|buttock)"
)
# (pattern, side, replacement pattern for the other side) — tried in order.
_SIDE_RULES = (
    (re.compile(r"(?i)left"), "left"),
    (re.compile(r"(?i)right"), "right"),
    (re.compile(r"(?:^|(?<=[:_.\s-]))L(?=[A-Z_.\s-]|$)"), "left"),  # LHipJoint, L_hip, mixamo:LArm
    (re.compile(r"(?:^|(?<=[:_.\s-]))R(?=[A-Z_.\s-]|$)"), "right"),
    (re.compile(r"(?i)(?:^|(?<=[:_.\s-]))l(?=[_.\s-])"), "left"),  # l_hip
    (re.compile(r"(?i)(?:^|(?<=[:_.\s-]))r(?=[_.\s-])"), "right"),
    (re.compile(r"(?i)(?<=[_.\s-])l$"), "left"),  # Foot_L, hand.l
    (re.compile(r"(?i)(?<=[_.\s-])r$"), "right"),
    (re.compile(r"(?:^|(?<=[:_.\s-]))l(?=" + _BODY_WORD + r")", re.IGNORECASE), "left"),  # lhand
    (re.compile(r"(?:^|(?<=[:_.\s-]))r(?=" + _BODY_WORD + r")", re.IGNORECASE), "right"),
)
_SWAP = {"left": "right", "right": "left"}


def joint_side(name: str) -> str | None:
    """ "left", "right" or None, from the joint's name."""
    for pattern, side in _SIDE_RULES:
        if pattern.search(name):
            return side
    return None


def mirror_name(name: str) -> str | None:
    """The name with its side token swapped (LeftArm → RightArm, Foot_L → Foot_R), or None."""
    for pattern, side in _SIDE_RULES:
        match = pattern.search(name)
        if match is None:
            continue
        token = match.group(0)
        other = _other_token(token, side)
        return name[: match.start()] + other + name[match.end() :]
    return None


def _other_token(token: str, side: str) -> str:
    target = _SWAP[side]
    if len(token) == 1:
        letter = target[0]
        return letter.upper() if token.isupper() else letter
    if token.isupper():
        return target.upper()
    if token[0].isupper():
        return target.capitalize()
    return target


def mirror_joint(skeleton: Skeleton, name: str) -> str | None:
    """The joint on the other side of the body (by name, then by the limb's structure)."""
    skeleton.index(name)  # KeyError for an unknown joint
    other = mirror_name(name)
    if other is not None and other in skeleton.names:
        return other
    limbs = _limbs(skeleton)
    j = skeleton.index(name)
    for key, joints in limbs.items():
        if j in joints:
            side, kind = key
            partner = limbs.get((_SWAP[side], kind))
            if partner is not None and len(partner) == len(joints):
                return skeleton.names[partner[joints.index(j)]]
    return None


def joint_groups(skeleton: Skeleton) -> dict[str, list[str]]:
    """Group name → joint names (file order), keys as in :data:`GROUP_NAMES`.

    "spine" holds the unsided joints from the root's child up to the head (the root itself,
    which carries the whole body's orientation, is in "all" only).
    """
    limbs = _limbs(skeleton)
    names = skeleton.names
    groups: dict[str, list[str]] = {"all": list(names)}
    in_limb = set()
    for side in ("left", "right"):
        for kind in ("leg", "arm"):
            joints = limbs.get((side, kind), [])
            in_limb.update(joints)
            groups[f"{side} {kind}"] = [names[j] for j in joints]
    roots = set(np.flatnonzero(skeleton.parents < 0).tolist())
    groups["spine"] = [
        n for j, n in enumerate(names) if j not in in_limb and j not in roots and not _sided(n)
    ]
    groups["legs"] = groups["left leg"] + groups["right leg"]
    groups["arms"] = groups["left arm"] + groups["right arm"]
    groups.update(_leg_roles(skeleton))
    return {key: groups[key] for key in GROUP_NAMES}


def _leg_roles(skeleton: Skeleton) -> dict[str, list[str]]:
    """ "thighs", "knees" and "ankles": the joints the paper's step edits boost, found as
    the feet are (by name, then by structure); empty when the skeleton has no legs."""
    from .feet import FeetError, find_feet

    try:
        feet = find_feet(skeleton)
    except FeetError:
        return {"thighs": [], "knees": [], "ankles": []}
    names = skeleton.names
    return {
        "thighs": [names[f.hip] for f in feet],
        "knees": [names[f.knee] for f in feet],
        "ankles": [names[f.ankle] for f in feet],
    }


def _sided(name: str) -> bool:
    return joint_side(name) is not None


def _limbs(skeleton: Skeleton) -> dict[tuple[str, str], list[int]]:
    """(side, "leg"|"arm") → joints of that limb, file order. Two limbs of one kind on one side
    (rare) are merged."""
    sides = [joint_side(n) for n in skeleton.names]
    parents = skeleton.parents
    if not any(sides):
        sides = _sides_by_geometry(skeleton)
    heights = _rest_heights(skeleton)
    root_height = heights[parents < 0].mean() if (parents < 0).any() else 0.0
    floor = heights.min()
    out: dict[tuple[str, str], list[int]] = {}
    for j, side in enumerate(sides):
        p = parents[j]
        if side is None or (p >= 0 and sides[p] == side):
            continue
        joints = _subtree(parents, j)
        kind = _limb_kind(skeleton, joints, heights, root_height, floor)
        out.setdefault((side, kind), []).extend(joints)
    return {key: sorted(v) for key, v in out.items()}


def _limb_kind(skeleton, joints, heights, root_height, floor) -> str:
    names = [skeleton.names[j] for j in joints]
    leg = sum(bool(_LEG_WORDS.search(n)) for n in names)
    arm = sum(bool(_ARM_WORDS.search(n)) for n in names)
    if leg != arm:
        return "leg" if leg > arm else "arm"
    lowest = heights[joints].min()
    return "leg" if lowest < (root_height + floor) / 2 else "arm"


def _subtree(parents: np.ndarray, j: int) -> list[int]:
    hit = np.zeros(len(parents), dtype=bool)
    hit[j] = True
    for k in range(j + 1, len(parents)):
        if parents[k] >= 0 and hit[parents[k]]:
            hit[k] = True
    return np.flatnonzero(hit).tolist()


def _rest_heights(skeleton: Skeleton) -> np.ndarray:
    pos = skeleton.rest_positions()
    spread = pos.max(axis=0) - pos.min(axis=0)
    up = 2 if spread[2] > spread[1] * 1.2 else 1  # Z-up when the Z extent is the tallest
    return pos[:, up]


def _sides_by_geometry(skeleton: Skeleton) -> list[str | None]:
    """No side in any name: limbs are the branches whose first joint sits off the midline;
    +X is taken as the character's left (a Y-up figure facing +Z)."""
    pos = skeleton.rest_positions()
    width = max(float(np.ptp(pos[:, 0])), 1e-9)
    sides: list[str | None] = [None] * skeleton.n_joints
    for j, p in enumerate(skeleton.parents):
        if p >= 0 and sides[p] is not None:
            sides[j] = sides[p]
        elif p >= 0 and abs(pos[j, 0]) > 0.05 * width and len(skeleton.children(int(p))) > 1:
            sides[j] = "left" if pos[j, 0] > 0 else "right"
    return sides
