"""Panels that follow an edit: at once on a lone change; during a drag after each result,
at most every LIVE_EVERY_MS, never later than MAX_WAIT_MS, and at once when the drag ends."""

from __future__ import annotations

from psygnal import Signal
from PySide6.QtWidgets import QWidget

from eqapp.qt.settle import LIVE_EVERY_MS, MAX_WAIT_MS, AfterResult


class FakeSession:
    busy_changed = Signal(bool)
    live_changed = Signal(bool)

    def __init__(self):
        self.busy = False
        self.live = False

    def set_busy(self, on: bool) -> None:
        self.busy = on
        self.busy_changed.emit(on)

    def set_live(self, on: bool) -> None:
        self.live = on
        self.live_changed.emit(on)


def _panel(qtbot):
    session, parent, calls = FakeSession(), QWidget(), []
    refresh = AfterResult(session, lambda: calls.append(1), parent)
    return session, refresh, calls, parent


def test_a_lone_change_refreshes_at_once(qtbot):
    session, refresh, calls, parent = _panel(qtbot)
    session.set_busy(True)  # a result is computing, but nobody is dragging
    refresh()
    assert calls == [1]
    parent.deleteLater()


def test_a_drag_refreshes_after_the_result_and_when_it_ends(qtbot):
    session, refresh, calls, parent = _panel(qtbot)
    session.set_live(True)
    session.set_busy(True)
    for _ in range(5):
        refresh()
    qtbot.wait(MAX_WAIT_MS // 3)
    assert calls == []  # the result is not in yet
    session.set_busy(False)
    qtbot.waitUntil(lambda: calls == [1], timeout=1000)
    session.set_busy(True)
    refresh()
    session.set_busy(False)
    qtbot.wait(LIVE_EVERY_MS // 4)
    assert calls == [1]  # ten times a second at most
    session.set_busy(True)
    refresh()
    session.set_live(False)  # released: what the drag changed shows now
    assert calls == [1, 1]
    qtbot.wait(MAX_WAIT_MS + 50)
    assert calls == [1, 1]  # and only once
    parent.deleteLater()


def test_a_slow_result_holds_a_panel_back_no_longer_than_max_wait(qtbot):
    session, refresh, calls, parent = _panel(qtbot)
    session.set_live(True)
    session.set_busy(True)
    refresh()
    qtbot.waitUntil(lambda: calls == [1], timeout=MAX_WAIT_MS + 500)
    parent.deleteLater()
