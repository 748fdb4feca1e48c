"""While a window lives, cyclic garbage is collected on the UI thread only (see
eqapp.qt.collector); automatic collection comes back when the last window goes."""

from __future__ import annotations

import gc
import threading

from PySide6.QtWidgets import QWidget

from eqapp.qt import collector
from eqapp.qt.collector import UiThreadCollector


class _Cycle:
    def __init__(self, log: list) -> None:
        self.me = self
        self.log = log

    def __del__(self) -> None:
        self.log.append(threading.get_ident())


def test_cycles_die_on_the_ui_thread_and_automatic_collection_comes_back(qtbot, monkeypatch):
    # as if no window were open (one a test left open would keep collection off)
    monkeypatch.setattr(collector, "_live", 0)
    was = gc.isenabled()
    gc.enable()
    try:
        _check(qtbot)
    finally:
        (gc.enable if was else gc.disable)()


def _check(qtbot) -> None:
    first, second = QWidget(), QWidget()
    a, b = UiThreadCollector(first), UiThreadCollector(second)
    assert not gc.isenabled()
    freed: list[int] = []

    def make_garbage() -> None:  # a worker allocating as much as numpy's code does
        for _ in range(20000):
            _Cycle(freed)

    worker = threading.Thread(target=make_garbage)
    worker.start()
    worker.join()
    assert freed == []  # nothing collected on the worker
    qtbot.waitUntil(lambda: len(freed) > 0, timeout=3000)
    assert set(freed) == {threading.get_ident()}
    a.stop()
    assert not gc.isenabled()  # the second window still lives
    b.stop()
    b.stop()  # a second stop (close, then destroyed) changes nothing
    assert gc.isenabled()
    first.deleteLater()
    second.deleteLater()
