"""The plots' throttle: first call at once, a burst coalesced, the last call never lost."""

from __future__ import annotations

from PySide6.QtWidgets import QWidget

from eqapp.qt.plots import _Throttle


def test_first_call_runs_at_once_and_a_burst_runs_once_more_later(qtbot):
    parent = QWidget()
    calls = []
    throttle = _Throttle(parent, 40, lambda: calls.append(len(calls)))
    throttle()
    assert calls == [0]
    for _ in range(10):
        throttle()
    assert calls == [0]  # held back while the interval runs
    qtbot.waitUntil(lambda: len(calls) == 2, timeout=1000)
    qtbot.wait(120)
    assert calls == [0, 1]  # the burst became one call; nothing further without new calls
    throttle()
    assert calls == [0, 1, 2]  # idle again: at once
    parent.deleteLater()
