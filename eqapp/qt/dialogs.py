"""Small dialogs and what they start from: the shortcuts list, where Open/Save dialogs open,
and Open Recent labels that tell two files of one name apart."""

from __future__ import annotations

import os
import sys
import sysconfig
from pathlib import Path

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QDialog, QDialogButtonBox, QLabel, QScrollArea, QVBoxLayout, QWidget

from .shortcuts import shortcuts_html


class ShortcutsDialog(QDialog):
    """Every shortcut, grouped, in a scrollable non-modal dialog (F1)."""

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.setWindowTitle("Keyboard shortcuts")
        self.label = QLabel(shortcuts_html())
        self.label.setTextFormat(Qt.TextFormat.RichText)
        self.label.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        scroll = QScrollArea()
        scroll.setWidget(self.label)
        scroll.setWidgetResizable(True)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Close)
        buttons.rejected.connect(self.close)
        layout = QVBoxLayout(self)
        layout.addWidget(scroll, 1)
        layout.addWidget(buttons)
        self.scroll = scroll
        self.resize(*self._fitting_size())

    def _fitting_size(self) -> tuple[int, int]:
        """Wide enough for the longest line (a fixed 520 px cut "…to the other side"), as
        tall as the list up to most of the screen: the list scrolls only up and down."""
        text = self.label.sizeHint()
        bar = self.scroll.verticalScrollBar().sizeHint().width()
        margins = self.layout().contentsMargins()
        chrome = margins.left() + margins.right() + 2 * self.scroll.frameWidth()
        screen = self.screen().availableGeometry()
        width = min(text.width() + bar + chrome, int(0.9 * screen.width()))
        height = min(text.height() + 80, int(0.8 * screen.height()))
        return width, height


def _install_folders() -> list[Path]:
    """Folders a user's clips never live in (the interpreter's and its packages')."""
    names = ("purelib", "platlib", "stdlib", "data")
    paths = {Path(p) for p in (sysconfig.get_paths().get(n) for n in names) if p}
    return [*paths, Path(sys.prefix), Path(sys.base_prefix)]


def is_user_folder(folder: Path) -> bool:
    """A folder a file dialog may start in: it exists, is writable, and is not inside the
    Python installation (the bundled sample clip lives in site-packages)."""
    try:
        folder = folder.resolve()
    except OSError:
        return False
    if not folder.is_dir() or not os.access(folder, os.W_OK):
        return False
    return not any(folder == p or p in folder.parents for p in _install_folders())


def start_folder(*candidates: Path | str | None) -> Path:
    """The first candidate that :func:`is_user_folder` accepts, else the home folder."""
    for candidate in candidates:
        if candidate and is_user_folder(Path(candidate)):
            return Path(candidate)
    return Path.home()


def recent_labels(paths: list[str]) -> list[str]:
    """Open Recent labels: the file name, then as many of its folders (innermost first
    shown last) as it takes to tell it from every other entry: "walk.bvh  (take1/mocap)"."""
    parts = [Path(p).parts[:-1] for p in paths]
    labels = []
    for k, (path, mine) in enumerate(zip(paths, parts, strict=True)):
        name = Path(path).name
        twins = [o for j, o in enumerate(parts) if j != k and Path(paths[j]).name == name]
        depth = 1
        while depth < len(mine) and any(o[-depth:] == mine[-depth:] for o in twins):
            depth += 1
        folder = str(Path(*mine[-depth:])) if mine else ""
        labels.append(f"{name}  ({'…/' if depth < len(mine) else ''}{folder})")
    return labels
