"""Text that ends in "…" where its room ends: a one-line label that never widens a panel,
and the window's status bar message.

Clip and joint names come from other people's files (``cmu_unidentified_jog``,
``CC_Base_L_Thigh, CC_Base_L_Calf, …``): laid out whole they set a panel's least width, and
inside the right column's scroll area that meant a horizontal scroll bar. The text is elided
at its end, a ``suffix`` (``" (follows)"``) kept whole after it; the tooltip has it all.
"""

from __future__ import annotations

from PySide6.QtCore import QRect, QSize, Qt
from PySide6.QtGui import QPainter
from PySide6.QtWidgets import QLabel, QSizePolicy, QStatusBar, QStyle, QStyleOption, QWidget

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


class ElidingStatusBar(QStatusBar):
    """A status bar whose message ends in "…" where its permanent widgets begin: Qt cuts it
    there mid-letter, so a long error ran into the clip's summary ("choose another C344
    frames · 120 fps"). ``currentMessage()`` stays whole; the window's tooltip has it too."""

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self._permanent: list[QWidget] = []
        self.messageChanged.connect(lambda _message: self.update())

    def addPermanentWidget(self, widget: QWidget, stretch: int = 0) -> None:
        self._permanent.append(widget)
        super().addPermanentWidget(widget, stretch)

    def message_rect(self) -> QRect:
        """Where the message is drawn: from the left margin to the first permanent widget
        shown (as Qt places it)."""
        right = self.width() - 12
        for widget in self._permanent:
            if widget.isVisible():
                right = min(right, widget.x() - 2)
        return QRect(6, 0, max(right - 6, 0), self.height())

    def shown_message(self) -> str:
        metrics = self.fontMetrics()
        return metrics.elidedText(
            self.currentMessage(), Qt.TextElideMode.ElideRight, self.message_rect().width()
        )

    def paintEvent(self, event) -> None:
        if not self.currentMessage():
            super().paintEvent(event)
            return
        painter = QPainter(self)
        option = QStyleOption()
        option.initFrom(self)
        self.style().drawPrimitive(QStyle.PrimitiveElement.PE_PanelStatusBar, option, painter, self)
        painter.setPen(self.palette().windowText().color())
        flags = Qt.AlignmentFlag.AlignLeading | Qt.AlignmentFlag.AlignVCenter
        painter.drawText(
            self.message_rect(), int(flags | Qt.TextFlag.TextSingleLine), self.shown_message()
        )
        painter.end()
