"""Python's cyclic garbage collected on the UI thread only, while a window lives.

Automatic collection runs in whichever thread happens to allocate: a worker deep in numpy
could be the one to free a closed dialog's widgets, and a QObject destroyed off the UI thread
takes Qt's locks and then waits for the GIL while the UI thread, holding the GIL, waits for
those locks (seen as a window-test hang, both threads asleep). So while a window lives,
automatic collection is off and a timer on the UI thread collects each generation when its
count passes the threshold automatic collection would have used (as pyqtgraph's
GarbageCollector does).
"""

from __future__ import annotations

import contextlib
import gc

from PySide6.QtCore import QObject, QTimer

#: How often the UI thread looks at the counts (young cycles wait at most this long).
COLLECT_EVERY_MS = 500

_live = 0  # collectors running; automatic collection is back when the last one stops
_automatic = True  # whether it was on before the first one started


class UiThreadCollector:
    def __init__(self, parent: QObject):
        global _live, _automatic
        if _live == 0:
            _automatic = gc.isenabled()
            gc.disable()
        _live += 1
        self._threshold = gc.get_threshold()
        self._running = True
        self._timer = QTimer(parent)
        self._timer.setInterval(COLLECT_EVERY_MS)
        self._timer.timeout.connect(self.check)
        self._timer.start()

    def check(self) -> None:
        counts = gc.get_count()
        for generation in (2, 1, 0):  # the oldest due, which takes the younger with it
            if counts[generation] > self._threshold[generation]:
                gc.collect(generation)
                return

    def stop(self) -> None:
        """Collect now, here, and give automatic collection back when no window is left."""
        global _live
        if not self._running:
            return
        self._running = False
        with contextlib.suppress(RuntimeError):  # its parent is gone, and the timer with it
            self._timer.stop()
        gc.collect()
        _live -= 1
        if _live == 0 and _automatic:
            gc.enable()
