"""The window's keyboard shortcuts in one table: the actions bind them, F1 lists them.

Redo gets Ctrl+Shift+Z *and* Ctrl+Y, each once: on Linux ``StandardKey.Redo`` already is
Ctrl+Shift+Z, and binding the same keys twice makes Qt report an "Ambiguous shortcut
overload" and do nothing on every press.
"""

from __future__ import annotations

from PySide6.QtGui import QKeySequence

#: (keys as shown, what they do), grouped as the help dialog lists them.
SHORTCUTS: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = (
    (
        "Playback",
        (
            ("Space", "play / pause"),
            ("← / →", "previous / next frame"),
            ("Home / End", "first / last frame"),
            ("[ / ]", "loop region starts / ends at the current frame"),
            ("Alt+[", "clear the loop region"),
        ),
    ),
    (
        "3D view",
        (
            ("F", "frame the character"),
            ("R", "follow the root"),
            ("G", "show the original as a ghost"),
            ("B", "original beside the edit, or over it"),
            ("1 / 3 / 7", "front / side / top view"),
            ("0", "reset the camera"),
            ("Left drag", "orbit; a click on a joint selects it (Ctrl adds)"),
            ("Right or middle drag", "pan"),
            ("Wheel", "zoom"),
        ),
    ),
    (
        "Editing",
        (
            ("Ctrl+Z", "undo (one slider drag is one step)"),
            ("Ctrl+Shift+Z or Ctrl+Y", "redo"),
            ("Ctrl+R", "repair feet (rectify)"),
            ("Ctrl+Shift+C / Ctrl+Shift+V", "copy / paste the gains of a joint"),
            ("Ctrl+M", "mirror the selected joints' gains to the other side"),
            ("Double-click a slider", "reset that band to 1"),
            ("\\ (hold)", "A/B: the unedited clip in the edit's place"),
            ("Ctrl+\\", "A/B on until pressed again"),
        ),
    ),
    (
        "Files",
        (
            ("Ctrl+O", "open a clip"),
            ("Ctrl+S", "save the edited clip"),
            ("Ctrl+Shift+S", "save the edited clip as…"),
            ("Ctrl+E", "export the loop region (a frame range)"),
            ("Ctrl+Alt+S", "save the recipe"),
            ("Ctrl+Q", "quit"),
            ("F1", "this list"),
        ),
    ),
)


def redo_keys() -> list[QKeySequence]:
    """Ctrl+Shift+Z, Ctrl+Y and the platform's Redo, each key sequence once."""
    keys: list[QKeySequence] = []
    candidates = [
        QKeySequence("Ctrl+Shift+Z"),
        QKeySequence("Ctrl+Y"),
        *QKeySequence.keyBindings(QKeySequence.StandardKey.Redo),
    ]
    for key in candidates:
        if not key.isEmpty() and all(key != k for k in keys):
            keys.append(key)
    return keys


def shortcuts_html() -> str:
    """The table as rich text for the help dialog."""
    rows = []
    for group, entries in SHORTCUTS:
        rows.append(f"<tr><td colspan=2><br><b>{group}</b></td></tr>")
        rows += [
            f"<tr><td><tt>{keys}</tt>&nbsp;&nbsp;</td><td>{what}</td></tr>"
            for keys, what in entries
        ]
    return "<table>" + "".join(rows) + "</table>"
