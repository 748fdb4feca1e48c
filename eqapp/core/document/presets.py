"""Gain presets: gains keyed by joint group ("legs", "thighs", "knees", …) or joint name.

Groups make one preset fit every skeleton whose joints eqapp recognises.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from ..motion.motion import Motion
from ..motion.skeleton import Skeleton

_LEG_GROUPS = ("legs", "left leg", "right leg", "thighs", "knees", "ankles")


@dataclass(frozen=True)
class Preset:
    name: str
    description: str
    gains: dict  # {group or joint: {band: gain}}


def load_preset(path: str | Path) -> Preset:
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}:{exc.lineno}: not valid JSON: {exc.msg}") from None
    for key in ("name", "gains"):
        if key not in data:
            raise ValueError(f"{path}: preset needs a {key!r} key")
    unknown = set(data) - {"name", "description", "gains"}
    if unknown:
        raise ValueError(f"{path}: unknown preset key {sorted(unknown)[0]!r}")
    return Preset(str(data["name"]), str(data.get("description", "")), dict(data["gains"]))


def builtin_presets() -> list[Preset]:
    from ...resources import _root

    folder = _root() / "presets"
    return [load_preset(p) for p in sorted(folder.glob("*.json"))]


def resolve_preset(preset: Preset, skeleton: Skeleton | Motion, bands: list[str]) -> dict:
    """{joint: {band: gain}} for this skeleton (or a clip: its motion finds unnamed legs);
    bands it lacks (D4 on a 3-level split) are skipped, a key that is neither a group nor a
    joint is an error naming it, and so is a leg group on a skeleton without legs."""
    from ..motion.roles import joint_groups

    groups = joint_groups(skeleton)
    names = skeleton.skeleton.names if isinstance(skeleton, Motion) else skeleton.names
    out: dict[str, dict[str, float]] = {}
    for key, band_gains in preset.gains.items():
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
        for joint in joints:
            for band, gain in band_gains.items():
                if band in bands:
                    out.setdefault(joint, {})[band] = float(gain)
    if not out:
        raise ValueError(f"preset {preset.name!r} names no joint of this skeleton")
    return out
