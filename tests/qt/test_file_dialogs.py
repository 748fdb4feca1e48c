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


def _answer_replace(qtbot, answers: list[bool], asked: list[str]):
    """Accept the save dialog, then answer each 'Replace the file?' box in turn (accepting
    the dialog again after a No); stops once the last answer is given."""
    from PySide6.QtWidgets import QMessageBox

    accepts = [None] * (answers.count(False) + 1)

    def poll():
        widget = QApplication.activeModalWidget()
        if isinstance(widget, QMessageBox) and answers:
            asked.append(widget.text())
            yes = answers.pop(0)
            button = QMessageBox.StandardButton.Yes if yes else QMessageBox.StandardButton.No
            widget.button(button).click()
        elif isinstance(widget, QFileDialog) and accepts:
            accepts.pop()
            widget.accept()
        if answers or accepts:
            QTimer.singleShot(80, poll)
        else:  # a question more than expected is answered No and recorded, not waited on
            QTimer.singleShot(300, extra)

    def extra():
        widget = QApplication.activeModalWidget()
        if isinstance(widget, QMessageBox):
            asked.append(widget.text())
            widget.button(QMessageBox.StandardButton.No).click()
            QTimer.singleShot(300, extra)
        elif isinstance(widget, QFileDialog):
            widget.reject()

    QTimer.singleShot(80, poll)


def test_replacing_a_file_is_asked_once_and_no_goes_back_to_the_dialog(qtbot, tmp_path):
    target = tmp_path / "walk_eq.bvh"
    target.write_text("x")
    asked: list[str] = []
    _answer_replace(qtbot, [False, True], asked)  # No, back in the dialog; then Yes
    path = file_dialogs.save_path(None, "Save edited BVH", str(target), "BVH (*.bvh)")
    assert path == str(target) and len(asked) == 2
    assert asked[0] == "walk_eq.bvh already exists. Do you want to replace it?"


def test_a_file_the_caller_asks_about_itself_is_not_asked_about_here(qtbot, tmp_path):
    opened = tmp_path / "walk.bvh"
    opened.write_text("x")
    asked: list[str] = []
    _answer_replace(qtbot, [], asked)
    path = file_dialogs.save_path(
        None, "Save edited BVH", str(opened), "BVH (*.bvh)", lambda p: p == opened
    )
    assert path == str(opened) and asked == []  # the window asks "the clip you opened"
