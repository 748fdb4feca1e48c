"""Presets in the window: what the menu lists, what one changes, and the state it gives, and
the animator's own presets (saved from the gains on screen into a folder of their own).

A preset *replaces* the gains (every joint back to 1, then the preset's), as a preset does
in an audio equalizer; merging into the current gains is offered, never silent. Keys of a
preset that name joints this clip lacks (a preset saved from another rig) are left out and
named in the status bar."""

from __future__ import annotations

import os
import re
from pathlib import Path

from PySide6.QtCore import QStandardPaths

from ..core.document.presets import (
    Preset,
    builtin_presets,
    load_preset,
    preset_of_gains,
    save_preset,
    unknown_keys,
)
from ..core.document.session import Session

__all__ = [
    "Preset",
    "builtin_presets",
    "preset_path",
    "preset_summary",
    "save_user_preset",
    "skipped_note",
    "user_presets",
    "user_presets_folder",
]

FOLDER_ENV = "EQAPP_PRESETS_DIR"


def skipped_note(session: Session, preset: Preset, limit: int = 3) -> str:
    """ "" or a line naming the preset's joints this clip lacks (they were left out)."""
    if session.clip is None:
        return ""
    missing = unknown_keys(preset, session.clip)
    if not missing:
        return ""
    shown = ", ".join(missing[:limit]) + (" …" if len(missing) > limit else "")
    noun = "joint" if len(missing) == 1 else "joints"
    return f"Preset {preset.name}: {len(missing)} {noun} not in this clip, left out ({shown})"


def preset_summary(session: Session, preset: Preset, limit: int = 6) -> str:
    """The description and which joints and bands the preset changes, for its tooltip."""
    try:
        targets = session.preset_gains(preset)
    except ValueError as exc:
        return f"{preset.description}\n({exc})".strip()
    joints = list(targets)
    bands = sorted({f"{b} ×{g:g}" for row in targets.values() for b, g in row.items()})
    shown = ", ".join(joints[:limit]) + (
        f" and {len(joints) - limit} more" if len(joints) > limit else ""
    )
    changes = f"Changes {shown}: {', '.join(bands)}" if joints else ""
    root = session.preset_root_gains(preset)
    if root:
        travel = ", ".join(f"{b} ×{g:g}" for b, g in root.items())
        changes = f"{changes}\nRoot travel: {travel}".strip()
    skipped = skipped_note(session, preset)
    return (
        f"{preset.description}\n{changes or 'Changes no joint of this clip'}\n"
        f"{skipped + chr(10) if skipped else ''}"
        "Replaces the current gains (you are asked first)"
    ).strip()


def user_presets_folder() -> Path:
    """Where the animator's presets live: ``$EQAPP_PRESETS_DIR`` (tests), else the app's
    configuration folder."""
    folder = os.environ.get(FOLDER_ENV)
    if not folder:
        location = QStandardPaths.StandardLocation.AppConfigLocation
        folder = str(Path(QStandardPaths.writableLocation(location)) / "presets")
    return Path(folder)


def user_presets() -> tuple[list[tuple[Path, Preset]], list[str]]:
    """([(file, preset)] of the saved presets by name, one line for each file that could not
    be read)."""
    folder = user_presets_folder()
    presets, problems = [], []
    for path in sorted(folder.glob("*.json")) if folder.is_dir() else []:
        try:
            presets.append((path, load_preset(path)))
        except ValueError as exc:
            problems.append(str(exc))
    return sorted(presets, key=lambda pair: pair[1].name.casefold()), problems


def preset_path(name: str) -> Path:
    """The file a preset of this name is saved to (its name made safe for a file name)."""
    stem = re.sub(r"[^\w\- ]+", "_", name).strip(" ._") or "preset"
    return user_presets_folder() / f"{stem[:80]}.json"


def save_user_preset(session: Session, name: str) -> tuple[Preset, Path]:
    """The gains on screen saved as a preset called ``name``; raises ValueError when no joint
    has a gain, OSError when the folder cannot be written."""
    if session.clip is None or session.equalizer is None:
        raise ValueError("open a clip first")
    gains, root = session.gains, session.state.equalize.root_dict()
    if not any(g != 1.0 for row in [*gains.values(), root] for g in row.values()):
        raise ValueError("no joint has a gain to save; drag a band first")
    clip = session.clip_path.name if session.clip_path else "the clip"
    description = f"Saved from {clip} ({session.clip.fps:g} fps)"
    preset = preset_of_gains(name, description, gains, session.clip, session.bands, root)
    path = preset_path(name)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_preset(preset, path)
    return preset, path
