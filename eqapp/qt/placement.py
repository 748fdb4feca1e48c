"""Where the main window opens: where the user left it, else a size that fits the screen."""

from __future__ import annotations

from PySide6.QtCore import QByteArray, QRect, QSettings, QSize
from PySide6.QtWidgets import QWidget

KEY = "window/geometry"
PREFERRED = QSize(1400, 900)
SCREEN_SHARE = 0.92  # of the available area: the window's frame and the panel stay visible


def place(window: QWidget, settings: QSettings) -> None:
    """Restore the window's last geometry (Qt moves it onto a screen that is still there),
    else open it at the preferred size cut to the screen and centred on it."""
    saved = settings.value(KEY)
    if isinstance(saved, QByteArray) and not saved.isEmpty() and window.restoreGeometry(saved):
        return
    screen = window.screen()
    if screen is None:
        window.resize(PREFERRED)
        return
    rect = fitted(screen.availableGeometry())
    window.resize(rect.size())
    window.move(rect.topLeft())


def fitted(area: QRect) -> QRect:
    """The preferred size, no larger than a share of ``area``, centred in it."""
    size = PREFERRED.boundedTo(
        QSize(int(area.width() * SCREEN_SHARE), int(area.height() * SCREEN_SHARE))
    )
    rect = QRect(area.topLeft(), size)
    rect.moveCenter(area.center())
    return rect


def remember(window: QWidget, settings: QSettings) -> None:
    settings.setValue(KEY, window.saveGeometry())
