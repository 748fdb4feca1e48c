"""The opened clip watched on disk: a change or a deletion is noticed, not just a touch."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from PySide6.QtCore import QFileSystemWatcher, QObject, QTimer, Signal

from ..core.document.session_io import with_frames
from ..core.document.sources import stamp_file
from ..core.document.state import SourceStamp
from .loader import one_line
from .undo import push_state

SETTLE_MS = 300  # an editor's save is several events; look once they have settled


class FileWatch(QObject):
    """Emits ``changed(path, what)`` with what = "changed" or "deleted", once per new
    content: a file rewritten with the same bytes (or only touched) says nothing."""

    changed = Signal(str, str)

    def __init__(self, parent: QObject | None = None):
        super().__init__(parent)
        self.path: Path | None = None
        self._known: SourceStamp | None = None  # the content last loaded or reported
        self._watcher = QFileSystemWatcher(self)
        self._watcher.fileChanged.connect(self._soon)
        # Editors save by writing a new file and renaming it over the old one; the watch
        # on the old file ends there, the folder's notices the new one.
        self._watcher.directoryChanged.connect(self._soon)
        self._timer = QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.setInterval(SETTLE_MS)
        self._timer.timeout.connect(self.check)

    def watch(self, path: Path | None, stamp: SourceStamp | None) -> None:
        old = self._watcher.files() + self._watcher.directories()
        if old:
            self._watcher.removePaths(old)
        self.path = None if path is None else Path(path).resolve()
        self._known = stamp
        if self.path is not None:
            self._watcher.addPath(str(self.path.parent))
            if self.path.exists():
                self._watcher.addPath(str(self.path))

    def expect(self, path: Path) -> None:
        """We just wrote ``path`` ourselves (a save over the opened clip): not news."""
        if self.path is not None and Path(path).resolve() == self.path:
            self._known = stamp_file(self.path)

    def _soon(self, *_args) -> None:
        self._timer.start()

    def check(self) -> None:
        if self.path is None:
            return
        if not self.path.exists():
            if self._known is not None:
                self._known = None
                self.changed.emit(str(self.path), "deleted")
            return
        if str(self.path) not in self._watcher.files():
            self._watcher.addPath(str(self.path))
        try:
            now = stamp_file(self.path)
        except OSError:
            return
        if now != self._known:
            self._known = now
            self.changed.emit(str(self.path), "changed")


def tell_file_changed(window, path: str, what: str) -> None:
    """The status bar says it, and a non-modal prompt offers to reload."""
    name = Path(path).name
    if what == "deleted":
        text = f"{name} was deleted from disk; the clip stays open here."
        window.statusBar().showMessage(text, 15000)
        window.ask_later("Clip deleted", text, {})
        return
    text = f"{name} changed on disk."
    window.statusBar().showMessage(text, 15000)
    question = f"{text} Reload it, keeping the edit?"
    window.ask_later("Clip changed", question, {"Reload": window.reload_clip})


def reload_clip(window) -> None:
    """The clip read again from disk, off the UI thread, with the edit (gains, bands, flags)
    kept; one undo step."""
    session = window.session
    path = session.clip_path
    if path is None:
        return

    def done(fresh) -> None:
        frames = session.state.clip_frames
        if frames is not None and frames[1] >= fresh.clip.n_frames:
            frames = None  # the file got shorter than the trim: all of it
        fresh = with_frames(fresh, frames)  # a trim is kept, as the rest of the edit
        after = replace(
            session.state,
            clip=fresh.clip,
            clip_stamp=fresh.clip_stamp,
            clip_frames=fresh.clip_frames,
            contacts=None,
        )
        push_state(window.undo, session, after, f"Reload {path.name}")

    window.loader.start(
        f"Reloading {path.name}…",
        lambda: session.load(path),
        done,
        lambda exc: window.show_error("Cannot reload the clip", one_line(exc)),
    )
