"""Gain presets: gains keyed by joint group ("legs", "thighs", "knees", …) or joint name.

Groups make one preset fit every skeleton whose joints eqapp recognises. A preset's bands
mean frequencies, not places in a list: ``fps`` is the frame rate its band names were
written at (``levels`` the split, by default the rate's own), and on a clip of another rate
each band takes the gain of the preset's band that holds the same frequencies
(:func:`~eqapp.core.edit.bands.band_shares`), so the same motion at 24, 30 or 120 frames a
second is changed alike. ``root_gains`` ({band: gain}) are the root travel's, the row of the
equalizer that scales how the body travels (a longer stride also goes further).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..edit.bands import band_shares, default_levels, shared_gains
from ..motion.atomic import NotARegularFile, atomic_write_text, read_regular_file
from ..motion.motion import Motion
from ..motion.roles import GROUP_NAMES
from ..motion.skeleton import Skeleton
from .state import RECIPE_GAIN_LIMIT

#: Presets are a few lines; a bigger file is not one.
MAX_PRESET_BYTES = 1 << 20
_LEG_GROUPS = ("legs", "left leg", "right leg", "thighs", "knees", "ankles")
_BAND = re.compile(r"A|D[1-9][0-9]?")


@dataclass(frozen=True)
class Preset:
    name: str
    description: str
    gains: dict  # {group or joint: {band: gain}}
    fps: float | None = None  # the rate the band names were written at; None: the clip's own
    levels: int | None = None  # the split they were written for; None: the rate's default
    root_gains: dict = field(default_factory=dict)  # {band: gain} of the root travel


def load_preset(path: str | Path) -> Preset:
    path = Path(path)
    try:
        data = json.loads(read_regular_file(path, MAX_PRESET_BYTES).decode("utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}:{exc.lineno}: not valid JSON: {exc.msg}") from None
    except NotARegularFile as exc:
        raise ValueError(f"{path}: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot read the preset: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: a preset is a JSON object with 'name' and 'gains'")
    for key in ("name", "gains"):
        if key not in data:
            raise ValueError(f"{path}: preset needs a {key!r} key")
    unknown = set(data) - {"name", "description", "gains", "fps", "levels", "root_gains"}
    if unknown:
        raise ValueError(f"{path}: unknown preset key {sorted(unknown)[0]!r}")
    fps = data.get("fps")
    if fps is not None and (not _is_number(fps) or not 0 < fps < 100_000):
        raise ValueError(f"{path}: fps: a frame rate above 0, not {fps!r}")
    levels = data.get("levels")
    if levels is not None and (fps is None or type(levels) is not int or not 1 <= levels <= 12):
        raise ValueError(f"{path}: levels: a whole number 1..12 beside an fps, not {levels!r}")
    gains = _checked_gains(path, data["gains"])
    root = _checked_gains(path, {"root_gains": data.get("root_gains", {})}, "")["root_gains"]
    fps = None if fps is None else float(fps)
    name, description = str(data["name"]), str(data.get("description", ""))
    return Preset(name, description, gains, fps, levels, root)


def is_preset_file(path: str | Path) -> bool:
    """Whether ``path`` reads as a preset (a JSON object with gains and no recipe marker), so
    a preset dropped on the window is applied, not opened as a recipe."""
    try:
        data = json.loads(read_regular_file(path, MAX_PRESET_BYTES))
    except (OSError, ValueError):  # NotARegularFile is a ValueError: the recipe reader says
        return False
    return isinstance(data, dict) and "gains" in data and "eqapp_recipe" not in data


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _checked_gains(path: Path, gains, prefix: str = "gains.") -> dict:
    """``gains`` checked as {key: {band: gain}}; ``prefix`` names where they are in the file."""
    if not isinstance(gains, dict):
        raise ValueError(f"{path}: gains: an object of groups or joints, each {{band: gain}}")
    for key, row in gains.items():
        where = f"{path}: {prefix}{key}"
        if not isinstance(row, dict):
            raise ValueError(f"{where}: an object of {{band: gain}}")
        for band, gain in row.items():
            if not _BAND.fullmatch(band):
                raise ValueError(f"{where}.{band}: a band is A or D1, D2, …")
            if not _is_number(gain) or abs(gain) > RECIPE_GAIN_LIMIT:
                raise ValueError(
                    f"{where}.{band}: a gain within ±{RECIPE_GAIN_LIMIT:g}, not {gain!r}"
                )
    return {key: {band: float(g) for band, g in row.items()} for key, row in gains.items()}


def save_preset(preset: Preset, path: str | Path) -> None:
    """Write ``preset`` as JSON, atomically (the old file is kept until the new one is whole)."""
    data: dict = {"name": preset.name, "description": preset.description}
    if preset.fps is not None:
        data["fps"] = preset.fps
        if preset.levels not in (None, default_levels(preset.fps)):
            data["levels"] = preset.levels
    data["gains"] = preset.gains
    if preset.root_gains:
        data["root_gains"] = preset.root_gains
    atomic_write_text(path, json.dumps(data, indent=2) + "\n")


def builtin_presets() -> list[Preset]:
    from ...resources import _root

    folder = _root() / "presets"
    return [load_preset(p) for p in sorted(folder.glob("*.json"))]


def unknown_keys(preset: Preset, skeleton: Skeleton | Motion) -> list[str]:
    """The preset's keys that are neither a joint group nor a joint of this skeleton (the
    joints a preset saved from another rig names by name)."""
    names = set(_names(skeleton))
    return [key for key in preset.gains if key not in GROUP_NAMES and key not in names]


def _names(skeleton: Skeleton | Motion) -> tuple[str, ...]:
    return skeleton.skeleton.names if isinstance(skeleton, Motion) else skeleton.names


def resolve_preset(
    preset: Preset,
    skeleton: Skeleton | Motion,
    bands: list[str],
    fps: float | None = None,
    skip_unknown: bool = False,
) -> dict:
    """{joint: {band: gain}} for this skeleton (or a clip: its motion finds unnamed legs) and
    its bands at ``fps`` (the clip's rate; None: the preset's band names as they are); bands
    it lacks (D4 on a 3-level split) are skipped, a key that is neither a group nor a joint
    is an error naming it (``skip_unknown``: left out, see :func:`unknown_keys`), and so is
    a leg group on a skeleton without legs."""
    from ..motion.roles import joint_groups

    groups = joint_groups(skeleton)
    names = _names(skeleton)
    skipped = set(unknown_keys(preset, skeleton)) if skip_unknown else set()
    shares = _shares(preset, bands, fps)
    out: dict[str, dict[str, float]] = {}
    for key, band_gains in preset.gains.items():
        if key in skipped:
            continue
        if key in groups and not groups[key] and key in _LEG_GROUPS:
            raise ValueError(
                f"preset {preset.name!r}: this skeleton has no legs eqapp recognises (no "
                f"{key}); the preset needs thighs, knees and ankles named like "
                f"LeftUpLeg/thigh_l/CC_Base_L_Thigh, or a clip whose motion shows two legs"
            )
        if key in groups:
            joints = groups[key]
        elif key in names:
            joints = [key]
        else:
            raise ValueError(
                f"preset {preset.name!r}: {key!r} is neither a joint group of this "
                f"skeleton nor one of its joints"
            )
        row = shared_gains(band_gains, shares)
        for joint in joints:
            if row:
                out.setdefault(joint, {}).update(row)
    if not out and not preset.root_gains:
        raise ValueError(f"preset {preset.name!r} names no joint of this skeleton")
    return out


def resolve_root_gains(preset: Preset, bands: list[str], fps: float | None = None) -> dict:
    """{band: gain} of the root travel the preset sets on a clip with these bands at ``fps``
    (carried by frequency as :func:`resolve_preset` carries the joints')."""
    return shared_gains(preset.root_gains, _shares(preset, bands, fps))


def _shares(preset: Preset, bands: list[str], fps: float | None) -> dict:
    if preset.fps is None or fps is None:
        return {band: {band: 1.0} for band in bands}
    levels = preset.levels or default_levels(preset.fps)
    return band_shares(preset.fps, levels, fps, bands)


def preset_of_gains(
    name: str,
    description: str,
    gains: dict,
    clip: Motion,
    bands: list[str],
    root_gains: dict | None = None,
) -> Preset:
    """A preset that gives ``clip`` its ``gains`` ({joint: {band: gain}}) and ``root_gains``
    ({band: gain} of the root travel; bands at 1 left out), written for any
    skeleton: a group holds the gain most of its joints have in a band when that puts more
    of them right than it puts wrong (broad groups first; narrower ones, applied after,
    mend the rest); only what no group says is kept under the joint's own name. Bands are
    written at the clip's rate."""
    from ..motion.roles import joint_groups

    groups = joint_groups(clip)
    # broad to narrow (a group holds at least the joints of any group inside it): a narrower
    # key, applied after, wins where they differ
    broad_first = sorted(GROUP_NAMES, key=lambda key: -len(groups[key]))
    names = clip.skeleton.names
    rows: dict[str, dict[str, float]] = {}
    for band in bands:
        want = {n: float(gains.get(n, {}).get(band, 1.0)) for n in names}
        have = dict.fromkeys(names, 1.0)
        for key in broad_first:
            members = groups[key]
            if not members:
                continue
            values = [want[n] for n in members]
            gain = max(set(values), key=values.count)
            mended = sum(have[n] != gain == want[n] for n in members)
            broken = sum(have[n] == want[n] != gain for n in members)
            if mended > broken:
                rows.setdefault(key, {})[band] = gain
                have.update(dict.fromkeys(members, gain))
        for n in names:
            if have[n] != want[n]:
                rows.setdefault(n, {})[band] = want[n]
    rank = {key: i for i, key in enumerate([*broad_first, *names])}
    ordered = {key: rows[key] for key in sorted(rows, key=rank.__getitem__)}
    levels = len(bands) - 1
    fps = round(float(clip.fps), 3)
    root = {band: float(g) for band, g in (root_gains or {}).items() if g != 1.0}
    levels_kept = None if levels == default_levels(fps) else levels
    return Preset(name, description, ordered, fps, levels_kept, root)
