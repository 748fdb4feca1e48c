"""Presets in the window: what the menu lists and the state one produces."""

from __future__ import annotations

from ..core.document.presets import Preset, builtin_presets, resolve_preset
from ..core.document.session import EditState, Session

__all__ = ["Preset", "builtin_presets", "preset_state"]


def preset_state(session: Session, preset: Preset) -> EditState:
    """The current gains with the preset's laid over them."""
    if session.clip is None or session.equalizer is None:
        raise ValueError("open a clip first")
    gains = session.gains
    for joint, bands in resolve_preset(preset, session.clip, session.bands).items():
        gains.setdefault(joint, {}).update(bands)
    return session.with_all_gains(gains)
