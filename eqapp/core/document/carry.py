"""A recipe made on one rig run on another: the joints it names carried across by role.

A batch runs one recipe over a library that mixes exporters. The recipe names the joints of
the clip it was made on (CMU's ``LeftUpLeg``); a Mixamo, Unreal or MakeHuman clip calls that
joint ``mixamorig:LeftUpLeg``, ``thigh_l`` or ``upperleg01.L``. :func:`carried` renames each
joint the clip lacks to the clip's joint of the same skeleton role (the pairing blend and
texture use, :func:`eqapp.core.edit.matching.joint_matches`), so "Longer steps" made on one rig
lengthens the steps of every rig. A joint with no counterpart keeps its name, and the recipe's
validation then names it. Its bands are carried by frequency
(:func:`eqapp.core.edit.bands.band_shares`): a library mixes frame rates too, and a 120 fps
clip's D3 (7.5–15 Hz) is a 30 fps clip's D1; a band finer than the clip's rate holds is
left out.

What a recipe holds of its own clip's frames is that file's alone: the frames kept of it (the
window trims a calibration T-pose frame 0) and contacts edited by hand on its timeline. On
another clip :func:`for_clip` drops both: the clip is read whole, as its file is, and its
contacts are detected. A 994-frame library clip was cut to the recipe clip's 100 frames, and
an 86-frame one failed, when a batch kept them.
"""

from __future__ import annotations

import copy

from ..edit.bands import band_names, band_shares, default_levels, shared_gains
from ..edit.matching import joint_matches
from ..motion.motion import Motion


def carried(recipe: dict, named_for: Motion, clip: Motion) -> dict:
    """``recipe`` (a dict) with the joints it names on ``named_for`` named as ``clip`` names
    them, where ``clip`` lacks the name, and its bands as ``clip``'s bands of the same
    frequencies; the recipe itself when nothing needs changing."""
    rename = _renames(named_for, clip)
    bands = _band_shares(recipe, named_for, clip)
    if not rename and bands is None:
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
        if bands is not None:
            _carry_bands(op, bands)
    return out


def _band_shares(recipe: dict, named_for: Motion, clip: Motion) -> dict | None:
    """{clip's band: {recipe's band: share}} (:func:`band_shares`), None when they are the
    same bands: gains written for a 120 fps clip's D3 (7.5–15 Hz) are a 30 fps clip's D1's."""
    levels = recipe.get("decomposition", {}).get("levels")
    ours = levels or default_levels(named_for.fps)
    theirs = levels or default_levels(clip.fps)
    shares = band_shares(named_for.fps, ours, clip.fps, band_names(theirs))
    return None if shares == {band: {band: 1.0} for band in band_names(ours)} else shares


def _carry_bands(op: dict, shares: dict) -> None:
    """The op's {band: value} rows in place: gains (and root gains) as the mean of the gains
    a band shares; texture and blend weights, which are taken whole, from the band that
    holds the most of it."""
    sources = {band: max(row, key=row.__getitem__) for band, row in shares.items()}

    def gains(row):
        return shared_gains(row, shares) if isinstance(row, dict) else row

    if isinstance(op.get("gains"), dict):
        op["gains"] = {joint: gains(row) for joint, row in op["gains"].items()}
    if "root_gains" in op:
        op["root_gains"] = gains(op["root_gains"])
    weights = op.get("weights")
    if isinstance(weights, dict):
        op["weights"] = {b: weights[s] for b, s in sources.items() if s in weights}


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
