"""The composition root: build the session and the window, open the first clip, run."""

from __future__ import annotations

import argparse
import os
import sys
import time


def build_window(path=None, play: bool = True, settings=None, background: bool = False):
    """The main window with ``path`` (or the bundled sample) open; QApplication must exist.
    ``background``: the window shows at once and the file is read off the UI thread (with a
    Cancel), playing once it is there."""
    from .qt.main_window import MainWindow
    from .resources import sample_clip

    window = MainWindow(settings=settings)
    target = path or sample_clip()
    if background:
        if play:
            _play_when_opened(window)
        window.open_path(target, background=True)
    elif window.open_path(target) and play:
        window.timeline.set_playing(True)
    return window


def _play_when_opened(window) -> None:
    def start() -> None:
        window.session.clip_changed.disconnect(start)
        window.timeline.set_playing(True)

    window.session.clip_changed.connect(start)


def main(args: argparse.Namespace) -> int:
    """Open the window as ``eqapp open`` was asked (``eqapp.cli`` parses the arguments)."""
    if args.file and not os.path.exists(args.file):
        print(f"eqapp: error: {args.file}: no such file", file=sys.stderr)
        return 2
    started = time.perf_counter()
    from .qt.autosave import SignalRelay

    signals = SignalRelay()  # first: a SIGTERM during start-up still autosaves and quits
    from PySide6.QtWidgets import QApplication

    from .core.threads import limit_process_threads
    from .qt.viewport import prepare_application

    limit_process_threads()  # the window's maths is small; BLAS threads only fight the UI's
    prepare_application()
    app = QApplication.instance() or QApplication([sys.argv[0]])
    app.setApplicationName("eqapp")
    app.setOrganizationName("eqapp")
    # The user's file is read off the UI thread: a big clip never holds up the window.
    window = build_window(args.file, play=not args.no_play, background=bool(args.file))
    window.show()
    signals.attach(window)
    window.offer_recovery()
    window.statusBar().showMessage(f"Ready in {time.perf_counter() - started:.1f} s", 4000)
    code = app.exec()
    signals.detach()
    # Tear the window (and its native GL view) down while the display is still there.
    import shiboken6

    shiboken6.delete(window)
    return code
