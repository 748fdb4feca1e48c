"""Window tests: a real window on Xvfb (pytest-xvfb starts it), OpenGL through Mesa."""

from __future__ import annotations

import gc
import os
from pathlib import Path

import numpy as np
import pytest
import shiboken6

os.environ.setdefault("QT_QPA_PLATFORM", "xcb")
os.environ.setdefault("LIBGL_ALWAYS_SOFTWARE", "1")

# Imported after the platform is chosen above.
from eqapp.qt.viewport import prepare_application

prepare_application()  # as the app does, before pytest-qt makes the QApplication

LEGS = ("LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg")
SHOTS = Path(os.environ.get("EQAPP_SCREENSHOTS", "/tmp/eqapp_screenshots"))


@pytest.fixture
def settings(tmp_path):
    from PySide6.QtCore import QSettings

    store = QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)
    yield store
    # Destroy it here, on the UI thread: left to the cycle collector it may be destroyed on
    # the worker thread, whose QSettings lock then deadlocks against the next window's.
    shiboken6.delete(store)


@pytest.fixture(autouse=True)
def autosave_folder(tmp_path, monkeypatch):
    """Every window of a test autosaves into the test's own folder, never the user's."""
    folder = tmp_path / "autosave"
    monkeypatch.setenv("EQAPP_AUTOSAVE_DIR", str(folder))
    return folder


@pytest.fixture(autouse=True)
def presets_folder(tmp_path, monkeypatch):
    """The animator's saved presets go to the test's own folder, never the user's."""
    folder = tmp_path / "presets"
    monkeypatch.setenv("EQAPP_PRESETS_DIR", str(folder))
    return folder


@pytest.fixture
def window(qtbot, settings):
    from PySide6.QtWidgets import QMessageBox

    from eqapp.app import build_window

    win = build_window(play=False, settings=settings)
    # No modal dialog may ever wait for a click that CI cannot give.
    win.ask_save = lambda doing: QMessageBox.StandardButton.Discard
    win.confirm = lambda *args: False
    win.resize(1280, 860)
    win.show()
    qtbot.waitExposed(win)
    wait_output(qtbot, win)
    yield win
    win.session.mark_saved()  # let the window close without asking
    win.close()
    win.session.runner.shutdown()
    # Delete it now, not at interpreter exit: by then pytest-xvfb has stopped the X server,
    # and tearing down the native GL window of the 3D view against a dead display crashes.
    shiboken6.delete(win)
    gc.collect()  # Qt objects in cycles die now, on this thread, not on a worker later


def wait_output(qtbot, win, previous=None, timeout=20000):
    """Until the worker has delivered an output different from ``previous``."""
    qtbot.waitUntil(
        lambda: win.session.output is not None and win.session.output is not previous,
        timeout=timeout,
    )
    qtbot.waitUntil(lambda: not win.session.busy, timeout=timeout)
    return win.session.output


def grab(widget) -> np.ndarray:
    """The widget's pixels as (H, W, 3) uint8; GL widgets through their framebuffer."""
    from PySide6.QtGui import QImage

    if hasattr(widget, "grabFramebuffer"):
        image = widget.grabFramebuffer()
    else:
        image = widget.grab().toImage()
    image = image.convertToFormat(QImage.Format.Format_RGB888)
    w, h = image.width(), image.height()
    data = np.frombuffer(image.constBits(), dtype=np.uint8, count=image.bytesPerLine() * h)
    return data.reshape(h, image.bytesPerLine())[:, : w * 3].reshape(h, w, 3).copy()


def save_shot(widget, name: str) -> Path:
    """A screenshot as a person sees it: ``grab()`` cannot see the native GL window of the
    3D view, so its framebuffer is painted in where it sits."""
    from PySide6.QtCore import QPoint, QRect
    from PySide6.QtGui import QPainter

    from eqapp.qt.viewport import QtViewport

    SHOTS.mkdir(parents=True, exist_ok=True)
    path = SHOTS / f"{name}.png"
    pixmap = widget.grab()
    views = [widget] if isinstance(widget, QtViewport) else widget.findChildren(QtViewport)
    painter = QPainter(pixmap)
    for view in views:
        image = view.grabFramebuffer()
        if not image.isNull():
            corner = QPoint(0, 0) if view is widget else view.mapTo(widget, QPoint(0, 0))
            painter.drawImage(QRect(corner, view.size()), image)
    painter.end()
    pixmap.save(str(path))
    return path


@pytest.fixture
def active_window(window, qtbot):
    """The window with keyboard focus, as a user's is (window shortcuts need it)."""
    from PySide6.QtWidgets import QApplication

    window.raise_()
    window.activateWindow()
    qtbot.waitUntil(lambda: QApplication.activeWindow() is window, timeout=5000)
    return window


def drag(band_slider, position: int) -> None:
    """Press, move, release: what a mouse drag does to a band's QSlider."""
    s = band_slider.slider
    s.setSliderDown(True)
    for value in np.linspace(s.value(), position, 6).astype(int)[1:]:
        s.setValue(int(value))
    s.setSliderDown(False)
