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


#: Passes of measuring and resizing before the column settles (the layout runs between).
FIT_PASSES = 3


class RightColumn(QObject):
    def __init__(self, window):
        super().__init__(window)
        self.window = window
        self.kind: type | None = None  # the operation kind the column was fitted to
        self._fitted_hint: int | None = None  # the page height it was fitted to
        self._passes = 0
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
        self.kind, self._fitted_hint, self._passes = kind, None, 0
        if kind is Equalize:
            self.window.resizeDocks(self._docks(), list(EQUALIZE_SHARE), Qt.Orientation.Vertical)
        else:
            self._refit.start()  # once the page shows the operation

    def _fit_panel(self) -> None:
        """Grow or shrink the Operations dock by what its page's scroll area lacks or has
        spare, measured on the laid-out widgets, again after the layout has run."""
        ops = self.window.operations
        page = ops.panels.get(self.kind)
        if self.kind is Equalize or page is None or not self._placed():
            return  # an equalize keeps its share: the sliders are what it edits
        hint = page.sizeHint().height()
        if hint == self._fitted_hint:
            return  # the same page size: a split the user dragged stays
        docks = self._docks()
        total = sum(d.height() for d in docks)
        spare = ops.scroll.viewport().height() - hint
        room = min(max(docks[1].height() - spare, 0), int(total * MOST_FOR_PANEL))
        if room == docks[1].height() or self._passes >= FIT_PASSES:
            self._fitted_hint, self._passes = hint, 0
            return
        self._passes += 1
        self.window.resizeDocks(docks, [total - room, room], Qt.Orientation.Vertical)
        self._refit.start()  # measure again once the docks have their new sizes

    def eventFilter(self, watched, event) -> bool:
        page = self.window.operations.panels.get(self.kind)
        if event.type() == QEvent.Type.LayoutRequest and watched is page:
            self._refit.start()  # once the page's layout has its new size
        return False
