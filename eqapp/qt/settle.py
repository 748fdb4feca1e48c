"""Panels that follow an edit refresh once its result is on screen, not before it.

A slider drag changes the gains about sixty times a second. Every panel that shows the gains
(the band meters, the operation rows, the contact strip) refreshed on each step, on the UI
thread, while the session's worker computed that step's result: in Python both need the
GIL, so each millisecond of refreshing was close to a millisecond more before the new pose
was drawn. Connected through :class:`AfterResult`, a panel refreshes at once on a lone change
(a click, an undo), but while a drag streams changes (``session.live``) once the result being
computed has been delivered and the 3D view has had its turn (a zero timer started after the
view's), or at the latest ``MAX_WAIT_MS`` after the change when results take longer than that,
and at once when the drag ends.
"""

from __future__ import annotations

from collections.abc import Callable

from PySide6.QtCore import QElapsedTimer, QObject, QTimer

#: A panel never lags the state by more than this, however slow the computation.
MAX_WAIT_MS = 150
#: While a drag streams, a panel refreshes at most this often: its figures then change ten
#: times a second, which reads as live, and cost a sixth of what sixty refreshes did.
LIVE_EVERY_MS = 100


class AfterResult(QObject):
    """``self()`` asks for ``fn()``; calls before it runs are coalesced into one."""

    def __init__(self, session, fn: Callable[[], None], parent: QObject):
        super().__init__(parent)
        self._session = session
        self._fn = fn
        self._pending = False
        self._soon = QTimer(self, singleShot=True, interval=0)
        self._soon.timeout.connect(self._run)
        self._latest = QTimer(self, singleShot=True, interval=MAX_WAIT_MS)
        self._latest.timeout.connect(self._run)
        session.busy_changed.connect(self._on_busy)
        session.live_changed.connect(self._on_live)
        self._since = QElapsedTimer()  # since the last refresh

    def __call__(self, *_args) -> None:
        if not self._session.live:
            self._pending = True
            self._run()
            return
        if not self._pending:
            self._pending = True
            self._latest.start()
        if not self._session.busy:
            self._run_soon()

    def _on_busy(self, busy: bool) -> None:
        if self._pending and not busy:
            self._run_soon()

    def _run_soon(self) -> None:
        waited = self._since.elapsed() if self._since.isValid() else LIVE_EVERY_MS
        self._soon.start(max(0, LIVE_EVERY_MS - waited))

    def _on_live(self, live: bool) -> None:
        if not live:  # the drag ended: what it changed shows now
            self._run()

    def _run(self) -> None:
        if not self._pending:
            return
        self._pending = False
        self._soon.stop()
        self._latest.stop()
        self._since.start()
        self._fn()
