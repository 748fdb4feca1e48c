"""A recipe made on one rig run on another: the joints it names carried across by role.

A batch runs one recipe over a library that mixes exporters. The recipe names the joints of
the clip it was made on (CMU's ``LeftUpLeg``); a Mixamo, Unreal or MakeHuman clip calls that
joint ``mixamorig:LeftUpLeg``, ``thigh_l`` or ``upperleg01.L``. :func:`carried` renames each
joint the clip lacks to the clip's joint of the same skeleton role (the pairing blend and
texture use, :func:`eqapp.core.edit.matching.joint_matches`), so "Longer steps" made on one rig
lengthens the steps of every rig. A joint with no counterpart keeps its name, and the recipe's
validation then names it.

What a recipe holds of its own clip's frames is that file's alone: the frames kept of it (the
window trims a calibration T-pose frame 0) and contacts edited by hand on its timeline. On
another clip :func:`for_clip` drops both: the clip is read whole, as its file is, and its
contacts are detected. A 994-frame library clip was cut to the recipe clip's 100 frames, and
an 86-frame one failed, when a batch kept them.
"""

from __future__ import annotations

import copy

from ..edit.matching import joint_matches
from ..motion.motion import Motion


def carried(recipe: dict, named_for: Motion, clip: Motion) -> dict:
    """``recipe`` (a dict) with the joints it names on ``named_for`` named as ``clip`` names
    them, where ``clip`` lacks the name; the recipe itself when nothing needs renaming."""
    rename = _renames(named_for, clip)
    if not rename:
        return recipe
    out = copy.deepcopy(recipe)
    for op in out.get("operations", []):
        if not isinstance(op, dict):
            continue  # validation reports it
        gains = op.get("gains")
        if op.get("op") == "equalize" and isinstance(gains, dict):
            op["gains"] = {rename.get(joint, joint): row for joint, row in gains.items()}
        joints = op.get("joints")
        if op.get("op") == "texture" and isinstance(joints, list):
            op["joints"] = [rename.get(joint, joint) for joint in joints]
    return out


def for_clip(recipe: dict, named_for: Motion, clip: Motion) -> dict:
    """``recipe`` (validated) run on ``clip`` in place of the clip it was made on
    (``named_for``): its joints carried by role, its clip's frames and hand-set contacts
    dropped. The recipe itself when there is nothing to change."""
    out = carried(recipe, named_for, clip)
    base = out["base"]
    trimmed = "frames" in out["sources"][base]
    by_hand = out.get("rectify", {}).get("contacts", "auto") != "auto"
    if not (trimmed or by_hand):
        return out
    out = copy.deepcopy(out) if out is recipe else out
    out["sources"][base].pop("frames", None)
    if by_hand:
        out["rectify"]["contacts"] = "auto"
    return out


def _renames(named_for: Motion, clip: Motion) -> dict[str, str]:
    theirs = set(clip.skeleton.names)
    ours, names = named_for.skeleton.names, clip.skeleton.names
    return {
        ours[j]: names[k]
        for j, k in joint_matches(named_for, clip).items()
        if ours[j] not in theirs
    }
