"""A one-line label that shortens its text to the room it is given, never widening a panel.

Clip and joint names come from other people's files (``cmu_unidentified_jog``,
``CC_Base_L_Thigh, CC_Base_L_Calf, …``): laid out whole they set a panel's least width, and
inside the right column's scroll area that meant a horizontal scroll bar. The text is elided
at its end, a ``suffix`` (``" (follows)"``) kept whole after it; the tooltip has it all.
"""

from __future__ import annotations

from PySide6.QtCore import QSize, Qt
from PySide6.QtWidgets import QLabel, QSizePolicy

#: The least width asked of the layout: room for a few letters and the ellipsis.
LEAST_WIDTH = 40


class ElidedLabel(QLabel):
    def __init__(self, text: str = "", suffix: str = "", bold: bool = False, parent=None):
        super().__init__(parent)
        self.setTextFormat(Qt.TextFormat.PlainText)
        self.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        if bold:
            font = self.font()
            font.setBold(True)
            self.setFont(font)
        self._full, self._suffix = "", ""
        self.set_full_text(text, suffix)

    def full_text(self) -> str:
        return self._full + self._suffix

    def set_full_text(self, text: str, suffix: str = "", tip: str | None = None) -> None:
        self._full, self._suffix = text, suffix
        self.setToolTip(self.full_text() if tip is None else tip)
        self._elide()

    def sizeHint(self) -> QSize:
        metrics = self.fontMetrics()
        return QSize(metrics.horizontalAdvance(self.full_text()), super().sizeHint().height())

    def minimumSizeHint(self) -> QSize:
        return QSize(LEAST_WIDTH, super().minimumSizeHint().height())

    def resizeEvent(self, event) -> None:
        super().resizeEvent(event)
        self._elide()

    def _elide(self) -> None:
        metrics = self.fontMetrics()
        room = max(self.contentsRect().width() - metrics.horizontalAdvance(self._suffix), 0)
        shown = metrics.elidedText(self._full, Qt.TextElideMode.ElideRight, room)
        self.setText(shown + self._suffix)
