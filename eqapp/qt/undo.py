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
