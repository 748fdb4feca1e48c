"""Nothing lost: the session autosaved as a recipe plus its undo history, recovery after a
crash, and POSIX signals seen while Qt's event loop runs.

The autosave file is ``session-<pid>.json`` in the platform's app-data folder (or
``$EQAPP_AUTOSAVE_DIR``); a clean close removes it, so a file whose process is gone is
what a crash (or SIGTERM, SIGHUP, a power cut) left behind, and the next start offers it.
It never holds the BVH: the clip is read again from its path.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from PySide6.QtCore import QObject, QSocketNotifier, QStandardPaths, QTimer

from ..core.document.session_io import edit_record, state_from_record
from ..core.motion.bvh import atomic_write_text

FOLDER_ENV = "EQAPP_AUTOSAVE_DIR"
INTERVAL_ENV = "EQAPP_AUTOSAVE_MS"
INTERVAL_MS = 10_000  # the most a change waits while changes keep coming (a long drag)
QUIET_MS = 1_500  # after the last change: a click or a released slider is on disk soon after
VERSION = 1


def autosave_folder() -> Path:
    """Where autosaves live: ``$EQAPP_AUTOSAVE_DIR`` (tests), else the app-data folder."""
    folder = os.environ.get(FOLDER_ENV)
    if not folder:
        location = QStandardPaths.StandardLocation.AppDataLocation
        folder = str(Path(QStandardPaths.writableLocation(location)) / "autosave")
    return Path(folder)


def _interval_ms() -> int:
    try:
        return max(10, int(os.environ.get(INTERVAL_ENV, INTERVAL_MS)))
    except ValueError:
        return INTERVAL_MS


def history(stack, session) -> tuple[list, int]:
    """(states, index): the undo steps of the clip on screen, from its opening on, and the
    position of the current one among them."""
    clip = session.state.clip
    commands = [stack.command(i) for i in range(stack.count())]
    applied = stack.index()
    opens = [
        i
        for i, c in enumerate(commands[:applied])
        if c.after.clip is clip and c.before.clip is not clip
    ]
    if not opens:
        return [session.state], 0
    start = opens[-1]
    states = [commands[start].after]
    for command in commands[start + 1 :]:  # redo steps too, while they edit this clip
        if command.before.clip is not clip or command.after.clip is not clip:
            break
        states.append(command.after)
    return states, applied - 1 - start


class Autosaver(QObject):
    """Writes the session ``QUIET_MS`` after the last change, and at most ``interval_ms``
    after the first change since the last write while changes keep coming (so a crash loses
    a second and a half of clicks, or that much of a long drag)."""

    def __init__(self, window, folder: Path | None = None, interval_ms: int | None = None):
        super().__init__(window)
        self.window = window
        self.folder = autosave_folder() if folder is None else Path(folder)
        self.path = self.folder / f"session-{os.getpid()}.json"
        interval = _interval_ms() if interval_ms is None else interval_ms
        self.timer = self._single_shot(interval)  # the latest a first change is written
        self.quiet = self._single_shot(min(QUIET_MS, interval))  # restarted by each change
        self._writer: ThreadPoolExecutor | None = None
        window.session.gains_changed.connect(self._on_change)
        window.session.dirty_changed.connect(self._on_change)
        window.undo.indexChanged.connect(self._on_change)

    def _single_shot(self, ms: int) -> QTimer:
        timer = QTimer(self)
        timer.setSingleShot(True)
        timer.setInterval(ms)
        timer.timeout.connect(lambda: self.save_now(wait=False))
        return timer

    def _on_change(self, *_args) -> None:
        if not self.timer.isActive():
            self.timer.start()
        self.quiet.start()

    def payload(self) -> dict | None:
        session = self.window.session
        if session.clip_path is None:
            return None
        states, index = history(self.window.undo, session)
        return {
            "eqapp_autosave": VERSION,
            "pid": os.getpid(),
            "saved_at": time.time(),
            "clip": str(Path(session.clip_path).resolve()),
            "dirty": session.dirty,
            "recipe": session.to_recipe(),  # replays with `eqapp apply`, even without eqapp
            "history": [edit_record(s) for s in states],
            "index": index,
            "current": edit_record(session.state),  # mid-drag, not yet an undo step
        }

    def save_now(self, wait: bool = True) -> Path | None:
        """Write the autosave; a failure goes to the status bar, never stops the window.
        ``wait=False`` (the timers'): the write and its fsync run on a writer thread, in
        order, so a slow disk never stalls a drag."""
        self.timer.stop()
        self.quiet.stop()
        try:
            payload = self.payload()
        except ValueError as exc:
            self._failed(exc)
            return None
        if payload is None:
            return None
        text = json.dumps(payload) + "\n"
        if self._writer is None:
            self._writer = ThreadPoolExecutor(max_workers=1, thread_name_prefix="eqapp-autosave")
        done = self._writer.submit(self._write, text)
        return done.result() if wait else self.path

    def _write(self, text: str) -> Path | None:
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            atomic_write_text(self.path, text)
        except OSError as exc:
            with contextlib.suppress(RuntimeError):  # the window may be gone by now
                self.window.poster.post(lambda e=exc: self._failed(e))
            return None
        return self.path

    def _failed(self, exc: Exception) -> None:
        self.window.statusBar().showMessage(f"Autosave failed: {exc}", 8000)

    def discard(self) -> None:
        """A clean close: nothing to recover (after any write still under way)."""
        self.timer.stop()
        self.quiet.stop()
        if self._writer is not None:
            self._writer.shutdown(wait=True)
            self._writer = None
        with contextlib.suppress(OSError):  # closing never fails over a stale autosave
            self.path.unlink(missing_ok=True)


# -- recovery ---------------------------------------------------------------------------------


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True  # someone else's process: not ours to take over
    return True


def orphans(folder: Path | None = None) -> list[Path]:
    """Autosaves whose process is gone, newest first."""
    folder = autosave_folder() if folder is None else Path(folder)
    found = []
    for path in folder.glob("session-*.json"):
        try:
            pid = int(path.stem.split("-", 1)[1])
        except ValueError:
            continue
        if pid != os.getpid() and not _alive(pid):
            found.append(path)
    return sorted(found, key=lambda p: p.stat().st_mtime, reverse=True)


def read_autosave(path: Path) -> dict:
    """The autosave's JSON; ValueError naming the file if it is not one."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a readable autosave ({exc})") from None
    if not isinstance(data, dict) or data.get("eqapp_autosave") != VERSION:
        raise ValueError(f"{path}: not an eqapp autosave of version {VERSION}")
    return data


def recovered_states(session, data: dict) -> tuple[list, int, object]:
    """(states, index, current) rebuilt on the clip read again from its path."""
    base = session.load(data["clip"])
    try:
        states = [state_from_record(base, r) for r in data["history"]]
        current = state_from_record(base, data["current"])
        index = int(data["index"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"the autosave is damaged ({exc})") from None
    if not states or not 0 <= index < len(states):
        raise ValueError("the autosave is damaged (no undo position)")
    return states, index, current


def without_missing_sources(data: dict) -> tuple[dict, list[str]]:
    """``data`` without the texture and blend clips whose files are gone (moved or deleted
    since the crash) and the operations that read them, and those files' names: the rest
    of the edit is recovered, not lost with them."""
    records = [*data.get("history", []), data.get("current", {})]
    paths = {n: p for r in records for n, p in (r.get("sources") or {}).items()}
    missing = {n for n, p in paths.items() if not Path(str(p)).is_file()}
    if not missing:
        return data, []
    out = dict(data)
    out["history"] = [_record_without(r, missing) for r in data.get("history", [])]
    out["current"] = _record_without(data.get("current", {}), missing)
    return out, sorted({Path(str(paths[n])).name for n in missing})


def _record_without(record: dict, missing: set[str]) -> dict:
    if "operations" not in record:  # a record from before the operation stack
        return record
    ops = record["operations"]
    kept = [k for k, op in enumerate(ops) if not set(_reads(op)) & missing]
    active = int(record.get("active", 0))
    # the active operation, or the nearest kept one before it
    active = max([i for i, k in enumerate(kept) if k <= active], default=0)
    out = dict(record, operations=[ops[k] for k in kept], active=active)
    out["sources"] = {n: p for n, p in record["sources"].items() if n not in missing}
    trims = record.get("source_frames", {})
    out["source_frames"] = {n: f for n, f in trims.items() if n not in missing}
    return out


def _reads(op: dict) -> list[str]:
    """The source names a recorded operation reads."""
    if op.get("op") == "texture":
        return [op["texture"]]
    return list(op.get("clips", [])) if op.get("op") == "blend" else []


def offer_recovery(window, folder: Path | None = None):
    """After a crash: a non-modal prompt offering the newest autosave left behind (None
    when there is none; autosaves of sessions that had no edit are removed unasked)."""
    for path in orphans(folder):
        try:
            data = read_autosave(path)
        except ValueError:
            path.unlink(missing_ok=True)
            continue
        if not data.get("dirty") and len(data.get("history", [])) <= 1:
            path.unlink(missing_ok=True)
            continue
        name = Path(str(data.get("clip", "?"))).name
        steps = len(data.get("history", [])) - 1
        text = (
            f"eqapp did not close cleanly. Recover the unsaved edits of {name} "
            f"({steps} undo step{'' if steps == 1 else 's'})?"
        )
        actions = {
            "Recover": lambda p=path: window.recover(p),
            "Discard": lambda p=path: p.unlink(missing_ok=True),
        }
        return window.ask_later("Recover unsaved edits", text, actions)
    return None


def recover(window, path: Path) -> bool:
    """The autosaved session back in ``window``, with its undo history and position."""
    from .loader import one_line
    from .undo import push_state

    session, undo = window.session, window.undo
    try:
        data = _with_clip_found(window, read_autosave(path))
        if data is None:
            return False  # the autosave stays, offered again at the next start
        data, gone = without_missing_sources(data)
        states, index, current = recovered_states(session, data)
    except (ValueError, OSError) as exc:
        window.show_error("Cannot recover", one_line(exc))
        return False
    if window.loader.busy:  # the file given at start would land over the recovered edit
        window.loader.cancel()
    base = undo.index()  # the steps after it (if undone) are replaced
    name = Path(states[0].clip_path).name
    push_state(undo, session, states[0], f"Recover {name}", saved=True)
    for k, state in enumerate(states[1:], 1):
        push_state(undo, session, state, f"Recovered step {k}")
    undo.setIndex(base + 1 + index)
    if current.edit_key() != session.state.edit_key():
        push_state(undo, session, current, "Recovered edit")
    window.output_path = None
    Path(path).unlink(missing_ok=True)
    window.autosave.save_now()
    _say_recovered(window, name, gone)
    return True


def _with_clip_found(window, data: dict) -> dict | None:
    """``data``, asking where its clip is when it is no longer where it was (None: not
    said)."""
    clip = Path(str(data["clip"]))
    if clip.is_file():
        return data
    found = window.locate_clip(clip.name)
    return dict(data, clip=str(found)) if found else None


def _say_recovered(window, name: str, gone: list[str]) -> None:
    note = ""
    if gone:  # said where it stays: a status line would pass before it was read
        window.show_error(
            "Recovered without some clips",
            f"Recovered the edits of {name} without the operations reading "
            f"{', '.join(gone)}: the file is no longer where it was (moved or deleted).",
        )
        note = f" (without {', '.join(gone)})"
    window.statusBar().showMessage(f"Recovered the edits of {name}{note}", 8000)


# -- signals ----------------------------------------------------------------------------------


class SignalRelay:
    """SIGTERM and SIGHUP autosave and quit; SIGINT closes the window as its close box does.

    Installed first thing, so a signal during start-up is kept and acted on once the window
    exists. Python runs a handler only when the interpreter gets control, which it does not
    while Qt's loop waits in C: ``set_wakeup_fd`` makes the C handler write to a socket whose
    notifier then runs a tiny Python slot. The handlers only schedule the work, so nothing
    runs in the middle of a paint (where a KeyboardInterrupt used to surface).
    """

    def __init__(self):
        self.window = None
        self.pending: list[int] = []
        self.signums = [signal.SIGTERM, signal.SIGINT]
        if hasattr(signal, "SIGHUP"):
            self.signums.append(signal.SIGHUP)
        for signum in self.signums:
            signal.signal(signum, self._on_signal)

    def attach(self, window) -> None:
        """Act on signals through ``window`` from now on (and on any that came already)."""
        reader, writer = socket.socketpair()
        reader.setblocking(False)
        writer.setblocking(False)
        signal.set_wakeup_fd(writer.fileno())
        notifier = QSocketNotifier(reader.fileno(), QSocketNotifier.Type.Read, window)
        notifier.activated.connect(lambda *_: _drain(reader))
        self._wakeup = (reader, writer, notifier)
        self.window = window
        for signum in self.pending:
            QTimer.singleShot(0, self._action(signum))
        self.pending = []

    def detach(self) -> None:
        """Default handlers again (the window is gone)."""
        self.window = None
        signal.set_wakeup_fd(-1)
        for signum in self.signums:
            signal.signal(signum, signal.SIG_DFL)

    def _on_signal(self, signum: int, _frame) -> None:
        if self.window is None:
            self.pending.append(signum)
        else:
            QTimer.singleShot(0, self._action(signum))

    def _action(self, signum: int):
        return self.window.close if signum == signal.SIGINT else self.window.terminate


def _drain(reader: socket.socket) -> None:
    try:
        while reader.recv(256):
            pass
    except BlockingIOError:
        pass
