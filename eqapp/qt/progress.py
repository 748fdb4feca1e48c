"""Progress for work that takes a while (decomposing a long clip, repairing feet): after
half a second of computing the status bar shows a busy bar and a Cancel button; Cancel goes
back to before the change that started the work (the computation's result is then dropped:
newest wins)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from PySide6.QtCore import Qt, QTimer, Signal
from PySide6.QtWidgets import (
    QApplication,
    QHBoxLayout,
    QLabel,
    QMainWindow,
    QProgressBar,
    QToolButton,
    QWidget,
)

#: Work shorter than this shows no progress at all (a slider drag's results take ~10 ms).
SHOW_AFTER_MS = 500


class BusyIndicator(QWidget):
    cancel_requested = Signal()

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.label = QLabel("computing…")
        self.bar = QProgressBar()
        self.bar.setRange(0, 0)  # how long is unknown: a moving bar
        self.bar.setFixedWidth(90)
        self.bar.setMaximumHeight(14)
        self.cancel = QToolButton()
        self.cancel.setText("Cancel")
        self.cancel.setToolTip("Stop waiting: go back to before the change being computed")
        self.cancel.clicked.connect(self.cancel_requested)
        layout = QHBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        for w in (self.label, self.bar, self.cancel):
            layout.addWidget(w)
        self._timer = QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.setInterval(SHOW_AFTER_MS)
        self._timer.timeout.connect(self._show_if_busy)
        self._busy = False
        self.setVisible(False)

    def set_busy(self, busy: bool, what: str = "computing…") -> None:
        self._busy = busy
        self.label.setText(what)
        if busy:
            if not self._timer.isActive() and not self.isVisible():
                self._timer.start()
        else:
            self._timer.stop()
            self.setVisible(False)

    def _show_if_busy(self) -> None:
        self.setVisible(self._busy)


@contextmanager
def writing(window: QMainWindow, message: str) -> Iterator[None]:
    """A wait cursor, and ``message`` painted in the status bar before the work starts, while
    the window's own thread writes a file: a long clip's save takes seconds (3 s at 100,000
    frames), during which the window could neither repaint nor say why."""
    bar = window.statusBar()
    bar.showMessage(message)
    bar.repaint()
    QApplication.setOverrideCursor(Qt.CursorShape.WaitCursor)
    try:
        yield
    finally:
        QApplication.restoreOverrideCursor()
        bar.clearMessage()
