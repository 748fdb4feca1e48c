"""The equalizer: one slider per band for the selected joints, and the joint × band matrix."""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtGui import QBrush, QColor, QUndoStack
from PySide6.QtWidgets import (
    QAbstractItemView,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from ..core.document.session import GAIN_RANGE, Session
from .band_slider import BandSlider
from .undo import push_state


class QtEqualizerPanel(QWidget):
    def __init__(self, session: Session, undo: QUndoStack, parent: QWidget | None = None):
        super().__init__(parent)
        self.session = session
        self.undo = undo
        self.sliders: dict[str, BandSlider] = {}
        self._drag_before = None
        self.heading = QLabel("Select joints to equalize")
        self.heading.setWordWrap(True)
        self.reset = QPushButton("Reset")
        self.reset.setToolTip("Set every band of the selected joints back to 1")
        self.reset.clicked.connect(self._on_reset)
        top = QHBoxLayout()
        top.addWidget(self.heading, 1)
        top.addWidget(self.reset)
        self.strip = QHBoxLayout()
        self.strip.setSpacing(4)
        layout = QVBoxLayout(self)
        layout.addLayout(top)
        layout.addLayout(self.strip, 1)
        session.decomposition_changed.connect(self._rebuild)
        session.selection_changed.connect(self._refresh)
        session.gains_changed.connect(self._refresh)
        session.clip_changed.connect(self._rebuild)

    # -- building ------------------------------------------------------------------------

    def _rebuild(self) -> None:
        for slider in self.sliders.values():
            self.strip.removeWidget(slider)
            slider.deleteLater()
        self.sliders = {}
        eq = self.session.equalizer
        if eq is None:
            self._refresh()
            return
        for band in eq.bands:
            slider = BandSlider(band, eq.band_hz[band])
            slider.drag_started.connect(self._on_drag_started)
            slider.gain_dragged.connect(lambda g, b=band: self._on_dragged(b, g))
            slider.drag_finished.connect(lambda b=band: self._on_drag_finished(b))
            slider.gain_set.connect(lambda g, b=band: self._on_set(b, g))
            slider.solo_toggled.connect(lambda on, b=band: self._on_flag("soloed", b, on))
            slider.mute_toggled.connect(lambda on, b=band: self._on_flag("muted", b, on))
            self.strip.addWidget(slider)
            self.sliders[band] = slider
        self._refresh()

    def _refresh(self) -> None:
        selected = self.session.selected
        enabled = bool(selected) and self.session.equalizer is not None
        for slider in self.sliders.values():
            slider.setEnabled(enabled)
        self.reset.setEnabled(enabled)
        if not selected:
            self.heading.setText("Select joints in the tree to equalize them")
        else:
            labels = selected.labels()
            names, more = ", ".join(labels[:4]), len(labels) - 4
            self.heading.setText(f"<b>{names}</b>" + (f" and {more} more" if more > 0 else ""))
        state = self.session.state
        for band, slider in self.sliders.items():
            gain, mixed = self.session.selected_gain(band)
            slider.set_gain(gain, mixed=mixed)
            slider.set_flags(band in state.soloed, band in state.muted)

    # -- editing ---------------------------------------------------------------------------

    def _on_drag_started(self) -> None:
        self._drag_before = self.session.state

    def _on_dragged(self, band: str, gain: float) -> None:
        # Live while dragging; the undo step is recorded once, on release.
        self.session.set_state(self.session.with_selected_gain(band, gain))

    def _on_drag_finished(self, band: str) -> None:
        before, self._drag_before = self._drag_before, None
        if before is not None and before is not self.session.state:
            push_state(self.undo, self.session, self.session.state, f"Drag {band}", before=before)

    def _on_set(self, band: str, gain: float) -> None:
        if self._drag_before is not None:
            return
        after = self.session.with_selected_gain(band, gain)
        push_state(self.undo, self.session, after, f"Set {band} to {gain:.2f}")

    def _on_flag(self, flag: str, band: str, on: bool) -> None:
        bands = set(getattr(self.session.state, flag))
        bands = bands | {band} if on else bands - {band}
        label = f"{'Solo' if flag == 'soloed' else 'Mute'} {band}"
        push_state(
            self.undo, self.session, self.session.with_flags(**{flag: frozenset(bands)}), label
        )

    def _on_reset(self) -> None:
        push_state(self.undo, self.session, self.session.with_selection_reset(), "Reset bands")


class QtGainMatrix(QTableWidget):
    """Every joint's gains at once, coloured; clicking a row selects that joint."""

    def __init__(self, session: Session, parent: QWidget | None = None):
        super().__init__(parent)
        self.session = session
        self.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        self.setSelectionMode(QAbstractItemView.SelectionMode.NoSelection)
        self.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
        self.verticalHeader().setDefaultSectionSize(18)
        self.setToolTip("Gain of every joint and band; click a joint to select it")
        self.cellClicked.connect(self._on_click)
        session.decomposition_changed.connect(self._rebuild)
        session.clip_changed.connect(self._rebuild)
        session.gains_changed.connect(self._on_gains_change)
        self._stale = True

    def _on_gains_change(self) -> None:
        # Hidden behind its tab most of the time: filled when shown, not on every drag step.
        self._stale = True
        if self.isVisible():
            self._fill()

    def showEvent(self, event) -> None:
        super().showEvent(event)
        if self._stale:
            self._fill()

    def _rebuild(self) -> None:
        eq = self.session.equalizer
        clip = self.session.clip
        if eq is None or clip is None:
            self.setRowCount(0)
            return
        table = self.session.gain_table()
        self.joints = list(table.rows)  # row labels: the root travel, then the joints
        self.bands = list(table.bands)
        self.setRowCount(len(table.rows))
        self.setColumnCount(len(table.bands))
        self.setHorizontalHeaderLabels(list(table.bands))
        self.setVerticalHeaderLabels(list(table.rows))
        self._fill()

    def _fill(self) -> None:
        if self.session.equalizer is None or not self.rowCount():
            return
        self._stale = False
        values = self.session.gain_table().values
        for r, row in enumerate(values):
            for c, gain in enumerate(row):
                text = f"{gain:.2f}"
                item = self.item(r, c)
                if item is None:
                    item = QTableWidgetItem()
                    item.setTextAlignment(Qt.AlignmentFlag.AlignCenter)
                    item.setForeground(QBrush(QColor(20, 20, 20)))
                    self.setItem(r, c, item)
                elif item.text() == text:
                    continue
                item.setText(text)
                item.setBackground(QBrush(gain_colour(gain)))

    def _on_click(self, row: int, _column: int) -> None:
        self.session.select_gain_row(row)


def gain_colour(gain: float) -> QColor:
    """White at 1, blue for cuts, orange-red for boosts."""
    if gain < 1.0:
        t = 1.0 - gain
        return QColor(int(255 - 150 * t), int(255 - 90 * t), 255)
    t = min(1.0, (gain - 1.0) / (GAIN_RANGE[1] - 1.0))
    return QColor(255, int(255 - 150 * t), int(255 - 210 * t))
