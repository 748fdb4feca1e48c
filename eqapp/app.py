"""The composition root: build the session and the window, open the first clip, run."""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence


def _args(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="eqapp", description="Open the eqapp window.")
    parser.add_argument("file", nargs="?", help="a BVH clip or a recipe (default: the sample walk)")
    parser.add_argument("--no-play", action="store_true", help="start paused")
    return parser.parse_args(list(argv))


def build_window(path=None, play: bool = True, settings=None):
    """The main window with ``path`` (or the bundled sample) open; QApplication must exist."""
    from .qt.main_window import MainWindow
    from .resources import sample_clip

    window = MainWindow(settings=settings)
    target = path or sample_clip()
    opened = window.open_path(target)
    if play and opened:
        window.timeline.set_playing(True)
    return window


def main(argv: Sequence[str] | None = None) -> int:
    args = _args(sys.argv[1:] if argv is None else argv)
    if args.file and not os.path.exists(args.file):
        print(f"eqapp: error: {args.file}: no such file", file=sys.stderr)
        return 2
    started = time.perf_counter()
    from PySide6.QtWidgets import QApplication

    from .qt.viewport import prepare_application

    prepare_application()
    app = QApplication.instance() or QApplication([sys.argv[0]])
    app.setApplicationName("eqapp")
    app.setOrganizationName("eqapp")
    window = build_window(args.file, play=not args.no_play)
    window.show()
    window.statusBar().showMessage(f"Ready in {time.perf_counter() - started:.1f} s", 4000)
    code = app.exec()
    # Tear the window (and its native GL view) down while the display is still there.
    import shiboken6

    shiboken6.delete(window)
    return code
