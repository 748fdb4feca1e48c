"""A dock's content that scrolls up and down when the dock is shorter than it."""

from __future__ import annotations

from PySide6.QtCore import QSize, Qt
from PySide6.QtWidgets import QFrame, QScrollArea, QWidget

#: The least a scrolled dock keeps: a tab bar and a few rows of what it holds.
LEAST_HEIGHT = 120


class VerticalScroller(QScrollArea):
    """``widget`` at its full height when there is room, scrolled when there is not: a
    window whose docks all insist on their whole height grows taller than a laptop screen
    (the equalizer with the contact strip and the warp pins: 751 px of a 700-px screen)."""

    def __init__(self, widget: QWidget):
        super().__init__()
        self.setWidget(widget)
        self.setWidgetResizable(True)
        self.setFrameShape(QFrame.Shape.NoFrame)
        self.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)

    # Widths are the content's own: a scroll bar, when one shows, takes its room from the
    # content (the band strip scrolls sideways), not from the 3D view beside the dock.
    def sizeHint(self) -> QSize:
        return self.widget().sizeHint()

    def minimumSizeHint(self) -> QSize:
        inner = self.widget().minimumSizeHint()
        return QSize(inner.width(), min(inner.height(), LEAST_HEIGHT))
