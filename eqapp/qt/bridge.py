"""Run callables on the UI thread, from any thread, without touching Qt off it.

A worker that emitted a queued Qt signal carrying a Python object could freeze the window:
Qt copies the argument under its signal-slot lock, and the copy needs the GIL; meanwhile the
UI thread, holding the GIL, could be destroying a QObject (a garbage-collected widget), which
takes a lock from the same pool. Each waited for the other (seen as a hang in the window
tests). So a worker only puts the callable in a queue and writes a byte to a socket; the UI
thread's QSocketNotifier wakes on it and runs what is queued. Neither step takes a Qt lock.
"""

from __future__ import annotations

import contextlib
import queue
import socket
import sys
from collections.abc import Callable

from PySide6.QtCore import QObject, QSocketNotifier


class UiPoster(QObject):
    """``post(fn)`` from any thread; ``fn()`` runs later on the thread this lives in."""

    def __init__(self, parent: QObject | None = None):
        super().__init__(parent)
        self._calls: queue.SimpleQueue[Callable[[], None]] = queue.SimpleQueue()
        self._wake, self._woken = socket.socketpair()
        for end in (self._wake, self._woken):
            end.setblocking(False)
        self._notifier = QSocketNotifier(self._woken.fileno(), QSocketNotifier.Type.Read, self)
        self._notifier.activated.connect(self._run)
        self.destroyed.connect(lambda *_: self._close())

    def post(self, fn: Callable[[], None]) -> None:
        self._calls.put(fn)
        # BlockingIOError: bytes already wait to be read (a wake-up is due); OSError: closed
        with contextlib.suppress(OSError):
            self._wake.send(b"\0")

    def _run(self, *_args) -> None:
        with contextlib.suppress(OSError):  # BlockingIOError: all read
            while self._woken.recv(4096):
                pass
        while True:
            try:
                fn = self._calls.get_nowait()
            except queue.Empty:
                return
            try:
                fn()
            except Exception:  # reported as a slot's would be; the next calls still run
                sys.excepthook(*sys.exc_info())

    def _close(self) -> None:
        for end in (self._wake, self._woken):
            end.close()
