"""Open and save dialogs: Qt's own (no desktop theme here) opens wide enough that a clip's
size, type and date read whole; a save starts at the suggested name and gives the path."""

from __future__ import annotations

from PySide6.QtCore import QTimer
from PySide6.QtWidgets import QApplication, QFileDialog, QTreeView

from eqapp.qt import file_dialogs


def _when_shown(qtbot, check):
    """Run ``check(dialog)`` on the dialog once it is up and lists its folder."""
    seen = []

    def poll():
        dialog = QApplication.activeModalWidget()
        details = dialog.findChild(QTreeView, "treeView") if dialog else None
        if details is None or details.model().rowCount(details.rootIndex()) == 0:
            QTimer.singleShot(50, poll)
            return
        seen.append(check(dialog, details))

    QTimer.singleShot(50, poll)
    return seen


def test_a_save_dialog_reads_whole_and_starts_at_the_suggestion(qtbot, tmp_path):
    with open(tmp_path / "a_long_clip_name_from_the_library.bvh", "wb") as fh:
        fh.truncate(64_000_000)  # listed as 61.0 MiB, written as nothing (sparse)
    suggestion = tmp_path / "walk_eq.bvh"

    def check(dialog: QFileDialog, details: QTreeView):
        qtbot.wait(300)  # the sizes and dates are filled in after the names
        header = details.header()
        cut = [
            c
            for c in range(header.count())
            if not header.isSectionHidden(c)
            and header.sectionSize(c) < details.sizeHintForColumn(c)
        ]
        state = (dialog.width(), dialog.height(), cut, dialog.selectedFiles())
        dialog.accept()
        return state

    seen = _when_shown(qtbot, check)
    path = file_dialogs.save_path(None, "Save edited BVH", str(suggestion), "BVH (*.bvh)")
    width, height, cut, selected = seen[0]
    screen = QApplication.primaryScreen().availableGeometry()
    assert width == min(file_dialogs.SIZE[0], int(0.9 * screen.width()))
    assert height == min(file_dialogs.SIZE[1], int(0.9 * screen.height()))
    assert cut == []  # every column whole: name, size, type, date
    assert selected == [str(suggestion)] and path == str(suggestion)


def test_a_cancelled_dialog_gives_nothing(qtbot, tmp_path):
    (tmp_path / "clip.bvh").write_text("x")
    seen = _when_shown(qtbot, lambda dialog, _details: dialog.reject())
    assert file_dialogs.open_path(None, "Open BVH", str(tmp_path), "BVH (*.bvh)") == ""
    assert len(seen) == 1
    seen = _when_shown(qtbot, lambda dialog, _details: dialog.reject())
    assert file_dialogs.open_paths(None, "Clips", str(tmp_path), "BVH (*.bvh)") == []
