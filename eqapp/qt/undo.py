"""Undo steps: every edit moves the session between two immutable states."""

from __future__ import annotations

from PySide6.QtGui import QUndoCommand, QUndoStack

from ..core.document.session import EditState, Session


class StateCommand(QUndoCommand):
    def __init__(
        self, session: Session, before: EditState, after: EditState, label: str, saved: bool = False
    ):
        super().__init__(label)
        self.session = session
        self.before = before
        self.after = after
        self.saved = saved

    def redo(self) -> None:
        if self.session.state is not self.after:
            self.session.set_state(self.after, saved=self.saved)

    def undo(self) -> None:
        self.session.set_state(self.before)


def push_state(
    stack: QUndoStack,
    session: Session,
    after: EditState,
    label: str,
    before: EditState | None = None,
    saved: bool = False,
) -> None:
    """Record one step from ``before`` (default: now) to ``after`` and apply it."""
    before = session.state if before is None else before
    if before is after and session.state is after:
        return
    stack.push(StateCommand(session, before, after, label, saved=saved))


class LiveDrag:
    """A drag's states shown as they come and recorded as one undo step on release; while it
    runs the session knows a drag streams (``session.live``: the panels that follow the
    state refresh after each result, see eqapp.qt.settle)."""

    def __init__(self, session: Session, undo: QUndoStack):
        self.session = session
        self.undo = undo
        self._before: EditState | None = None

    @property
    def dragging(self) -> bool:
        return self._before is not None

    def begin(self) -> None:
        self._before = self.session.state
        self.session.live = True

    def end(self, label: str) -> None:
        before, self._before = self._before, None
        self.session.live = False
        if before is not None and before is not self.session.state:
            push_state(self.undo, self.session, self.session.state, label, before=before)
