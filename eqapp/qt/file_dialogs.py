"""Open and save dialogs: the desktop's own where it has one, else Qt's, sized to be read.

Without a platform theme (a bare window manager, a remote session) Qt draws its own dialog
at 632 x 412: a clip's size, type and date were cut to "61....MiB", "pla...ent" and
"24 12 2...6 11:11". Here it opens wide enough for them, the name column taking what is left.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from PySide6.QtWidgets import QFileDialog, QHeaderView, QMessageBox, QTreeView, QWidget

#: what the open and save dialogs of clips list
BVH_FILTER = "BVH motion (*.bvh);;All files (*)"

#: Qt's own dialog at this size shows a name, size, type and date whole (at most 90% of
#: the screen it opens on)
SIZE = (900, 560)


def open_path(parent: QWidget, caption: str, folder: str, filter: str) -> str:
    """One existing file chosen, or "" when cancelled."""
    chosen = _run(parent, caption, folder, filter, QFileDialog.FileMode.ExistingFile)
    return chosen[0] if chosen else ""


def open_paths(parent: QWidget, caption: str, folder: str, filter: str) -> list[str]:
    return _run(parent, caption, folder, filter, QFileDialog.FileMode.ExistingFiles)


def save_path(
    parent: QWidget,
    caption: str,
    suggestion: str,
    filter: str,
    asked_after: Callable[[Path], bool] | None = None,
) -> str:
    """Where to write, starting at ``suggestion``; asks before replacing a file, once: not
    about a file ``asked_after`` names (the caller asks about it in its own words, as of
    the clip that was opened, which Qt's question and then eqapp's asked about twice).
    Answering No goes back to the dialog."""
    while True:
        mode = QFileDialog.FileMode.AnyFile
        chosen = _run(parent, caption, suggestion, filter, mode, save=True)
        if not chosen:
            return ""
        path = Path(chosen[0])
        if not path.exists() or (asked_after and asked_after(path)) or _replace(parent, path):
            return chosen[0]
        suggestion = chosen[0]


def _replace(parent: QWidget, path: Path) -> bool:
    answer = QMessageBox.question(
        parent, "Replace the file?", f"{path.name} already exists. Do you want to replace it?"
    )
    return answer == QMessageBox.StandardButton.Yes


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
        dialog.setOption(QFileDialog.Option.DontConfirmOverwrite)  # save_path asks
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
