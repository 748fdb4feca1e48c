"""Files read off the UI thread, one at a time, with a Cancel: the window never freezes on
a big clip or a FIFO, and the clip on screen stays until the new one is ready."""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable

from PySide6.QtCore import QObject, Qt, QTimer
from PySide6.QtWidgets import QProgressDialog

PROGRESS_AFTER_MS = 500  # a quick read shows no dialog at all


class Loader(QObject):
    """``start(label, read, done, failed)``: ``read()`` runs on a daemon thread (a read
    blocked on a FIFO never holds up quitting); ``done(value)`` or ``failed(exc)`` then runs
    on the UI thread, unless the load was cancelled or superseded by a newer one."""

    def __init__(self, window, post: Callable[[Callable[[], None]], None]):
        super().__init__(window)
        self.window = window
        self._post = post
        self._serial = 0
        self._running: int | None = None
        self.progress: QProgressDialog | None = None
        self._show_timer = QTimer(self)
        self._show_timer.setSingleShot(True)
        self._show_timer.setInterval(PROGRESS_AFTER_MS)
        self._show_timer.timeout.connect(self._show_progress)
        self._label = ""

    @property
    def busy(self) -> bool:
        return self._running is not None

    def start(self, label: str, read: Callable, done: Callable, failed: Callable) -> None:
        self._serial += 1
        serial = self._running = self._serial
        self._label = label

        def run() -> None:
            try:
                value, error = read(), None
            except Exception as exc:  # shown to the user by ``failed``, never a crash
                value, error = None, exc
            with contextlib.suppress(RuntimeError):  # the window closed during the read
                self._post(lambda: self._finish(serial, value, error, done, failed))

        threading.Thread(target=run, name="eqapp-load", daemon=True).start()
        self._show_timer.start()

    def cancel(self) -> None:
        """Forget the running load; the clip on screen stays."""
        self._running = None
        self._close_progress()
        self.window.statusBar().showMessage("Opening cancelled", 4000)

    def _finish(self, serial: int, value, error, done, failed) -> None:
        if serial != self._running:
            return  # cancelled, or a newer load started
        self._running = None
        self._close_progress()
        if error is None:
            done(value)
        else:
            failed(error)

    def _show_progress(self) -> None:
        if self._running is None:
            return
        box = QProgressDialog(self._label, "Cancel", 0, 0, self.window)
        box.setWindowTitle("Opening")
        box.setWindowModality(Qt.WindowModality.WindowModal)
        box.setMinimumDuration(0)
        box.canceled.connect(self.cancel)
        box.show()
        self.progress = box

    def _close_progress(self) -> None:
        self._show_timer.stop()
        if self.progress is not None:
            box, self.progress = self.progress, None
            box.canceled.disconnect(self.cancel)
            box.close()
            box.deleteLater()


def one_line(exc: BaseException) -> str:
    """An error as the user reads it: one line, never a traceback."""
    if isinstance(exc, MemoryError):
        return "the file is too large to read"
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0]
