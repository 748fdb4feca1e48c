"""The window opens where it fits: cut to a small screen, where the user left it after."""

from __future__ import annotations

import shiboken6
from PySide6.QtCore import QRect, QSize

from eqapp.qt.placement import PREFERRED, fitted


def test_a_small_screen_cuts_the_window_and_centres_it():
    area = QRect(0, 0, 1024, 700)
    rect = fitted(area)
    assert area.contains(rect)
    assert rect.size() == QSize(942, 644)
    assert abs(rect.center().x() - area.center().x()) <= 1
    assert abs(rect.center().y() - area.center().y()) <= 1


def test_a_large_screen_gets_the_preferred_size_on_its_own_origin():
    area = QRect(1920, 40, 2560, 1400)  # a second monitor, below a top bar
    rect = fitted(area)
    assert rect.size() == PREFERRED
    assert area.contains(rect)


def _open(qtbot, settings):
    from eqapp.app import build_window

    win = build_window(play=False, settings=settings)
    win.show()
    qtbot.waitExposed(win)
    return win


def _close(win):
    win.session.mark_saved()
    win.close()
    win.session.runner.shutdown()
    shiboken6.delete(win)


def test_the_window_fits_its_screen_then_reopens_as_left(qtbot, settings):
    first = _open(qtbot, settings)
    area = first.screen().availableGeometry()
    assert first.width() <= area.width() and first.height() <= area.height()
    first.resize(1010, 690)
    first.move(area.left() + 40, area.top() + 30)
    qtbot.waitUntil(lambda: first.size() == QSize(1010, 690))
    _close(first)
    again = _open(qtbot, settings)
    try:
        assert again.size() == QSize(1010, 690)
    finally:
        _close(again)
