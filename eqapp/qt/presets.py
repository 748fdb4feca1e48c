"""Presets in the window: what the menu lists and the state one produces."""

from __future__ import annotations

from ..core.document.presets import Preset, builtin_presets
from ..core.document.session import EditState, Session

__all__ = ["Preset", "builtin_presets", "preset_state"]


def preset_state(session: Session, preset: Preset) -> EditState:
    """The current gains with the preset's laid over them (the session builds them)."""
    return session.with_preset(preset)
