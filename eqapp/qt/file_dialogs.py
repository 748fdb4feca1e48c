"""Open and save dialogs: the desktop's own where it has one, else Qt's, sized to be read.

Without a platform theme (a bare window manager, a remote session) Qt draws its own dialog
at 632 x 412: a clip's size, type and date were cut to "61....MiB", "pla...ent" and
"24 12 2...6 11:11". Here it opens wide enough for them, the name column taking what is left.
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtWidgets import QFileDialog, QHeaderView, QTreeView, QWidget

#: Qt's own dialog at this size shows a name, size, type and date whole (at most 90% of
#: the screen it opens on)
SIZE = (900, 560)


def open_path(parent: QWidget, caption: str, folder: str, filter: str) -> str:
    """One existing file chosen, or "" when cancelled."""
    chosen = _run(parent, caption, folder, filter, QFileDialog.FileMode.ExistingFile)
    return chosen[0] if chosen else ""


def open_paths(parent: QWidget, caption: str, folder: str, filter: str) -> list[str]:
    return _run(parent, caption, folder, filter, QFileDialog.FileMode.ExistingFiles)


def save_path(parent: QWidget, caption: str, suggestion: str, filter: str) -> str:
    """Where to write, starting at ``suggestion`` (asks before replacing a file)."""
    chosen = _run(parent, caption, suggestion, filter, QFileDialog.FileMode.AnyFile, save=True)
    return chosen[0] if chosen else ""


def folder_path(parent: QWidget, caption: str, folder: str) -> str:
    chosen = _run(parent, caption, folder, "", QFileDialog.FileMode.Directory)
    return chosen[0] if chosen else ""


def _run(parent, caption, start, filter, mode, save: bool = False) -> list[str]:
    dialog = QFileDialog(parent, caption)
    dialog.setFileMode(mode)
    if mode == QFileDialog.FileMode.Directory:
        dialog.setOption(QFileDialog.Option.ShowDirsOnly)
    else:
        dialog.setNameFilter(filter)
    start_path = Path(start)
    if save:
        dialog.setAcceptMode(QFileDialog.AcceptMode.AcceptSave)
        dialog.setDirectory(str(start_path.parent))
        dialog.selectFile(start_path.name)
    else:
        dialog.setDirectory(str(start_path))
    _readable(dialog)
    return dialog.selectedFiles() if dialog.exec() else []


def _readable(dialog: QFileDialog) -> None:
    """Qt's own dialog (none of this touches a native one) wide enough for its columns."""
    details = dialog.findChild(QTreeView, "treeView")
    if details is None:
        return
    screen = (dialog.parentWidget() or dialog).screen().availableGeometry()
    width, height = SIZE
    dialog.resize(min(width, int(0.9 * screen.width())), min(height, int(0.9 * screen.height())))
    header = details.header()
    header.setStretchLastSection(False)
    header.setSectionResizeMode(0, QHeaderView.ResizeMode.Stretch)
    for column in range(1, header.count()):
        header.setSectionResizeMode(column, QHeaderView.ResizeMode.ResizeToContents)
