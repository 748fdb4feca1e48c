"""Presets in the window: what the menu lists, what one changes, and the state it gives.

A preset *replaces* the gains (every joint back to 1, then the preset's), as a preset does
in an audio equalizer; merging into the current gains is offered, never silent."""

from __future__ import annotations

from ..core.document.presets import Preset, builtin_presets, resolve_preset
from ..core.document.session import EditState, Session

__all__ = ["Preset", "builtin_presets", "preset_state", "preset_summary", "preset_targets"]


def preset_targets(session: Session, preset: Preset) -> dict[str, dict[str, float]]:
    """{joint: {band: gain}} the preset sets on this clip; raises ValueError without one."""
    if session.clip is None or session.equalizer is None:
        raise ValueError("open a clip first")
    return resolve_preset(preset, session.clip.skeleton, session.bands)


def preset_state(session: Session, preset: Preset, merge: bool = False) -> EditState:
    """The preset's gains alone (``merge``: laid over the current gains)."""
    if merge:
        return session.with_preset(preset)
    return session.with_all_gains(preset_targets(session, preset), {})


def preset_summary(session: Session, preset: Preset, limit: int = 6) -> str:
    """The description and which joints and bands the preset changes, for its tooltip."""
    try:
        targets = preset_targets(session, preset)
    except ValueError as exc:
        return f"{preset.description}\n({exc})".strip()
    joints = list(targets)
    bands = sorted({f"{b} ×{g:g}" for row in targets.values() for b, g in row.items()})
    shown = ", ".join(joints[:limit]) + (
        f" and {len(joints) - limit} more" if len(joints) > limit else ""
    )
    return (
        f"{preset.description}\nChanges {shown or 'no joint of this clip'}: "
        f"{', '.join(bands)}\nReplaces the current gains (you are asked first)"
    ).strip()
