"""The right column's room shared between the equalizer's sliders and the Operations dock.

While an equalize is the active operation the sliders get most of it; while a texture or a
blend is, its panel gets what it needs to show whole (up to three quarters) and the sliders
the rest. A blend panel builds its rows after the operation is added, so the panel's need is
read again whenever its page lays itself out anew (a row added or removed); a split the user
dragged stays while they edit the same operation kind and the page keeps its size.
"""

from __future__ import annotations

from PySide6.QtCore import QEvent, QObject, Qt, QTimer

from ..core.document.state import Equalize

#: The equalizer's share and the Operations dock's while an equalize is active.
EQUALIZE_SHARE = (3, 1)
#: At most this much of the column goes to a texture or blend panel.
MOST_FOR_PANEL = 3 / 4


class RightColumn(QObject):
    def __init__(self, window):
        super().__init__(window)
        self.window = window
        self.kind: type | None = None  # the operation kind the column was fitted to
        self.fitted_need: int | None = None
        self._refit = QTimer(self, singleShot=True, interval=0)
        self._refit.timeout.connect(self._fit_panel)
        for page in window.operations.panels.values():
            page.installEventFilter(self)

    def _docks(self):
        return [self.window.equalizer_dock, self.window.operations.parentWidget()]

    def _placed(self) -> bool:
        """Both docks in the column (not floating, hidden or not yet shown)."""
        return not any(d.isFloating() or not d.isVisible() for d in self._docks())

    def fit(self) -> None:
        """Fit the column to the active operation's kind, when that kind changed."""
        kind = type(self.window.operations.edits.op)
        kind = Equalize if kind is type(None) else kind
        if kind is self.kind or not self._placed():
            return
        self.kind, self.fitted_need = kind, None
        if kind is Equalize:
            self.window.resizeDocks(self._docks(), list(EQUALIZE_SHARE), Qt.Orientation.Vertical)
        else:
            self._fit_panel()

    def _fit_panel(self) -> None:
        ops = self.window.operations
        if self.kind in (None, Equalize) or not self._placed():
            return
        need = ops.room_for(self.kind)
        if need == self.fitted_need:
            return  # the same page size: a split the user dragged stays
        self.fitted_need = need
        docks = self._docks()
        total = sum(d.height() for d in docks)
        title = docks[1].height() - ops.height()
        room = min(need + title, int(total * MOST_FOR_PANEL))
        self.window.resizeDocks(docks, [total - room, room], Qt.Orientation.Vertical)

    def eventFilter(self, watched, event) -> bool:
        if event.type() == QEvent.Type.LayoutRequest and self.kind is not Equalize:
            page = self.window.operations.panels.get(self.kind)
            if watched is page:
                self._refit.start()  # once the page's layout has its new size
        return False
