"""The equalizer: one slider per band for the selected joints, and the joint × band matrix."""

from __future__ import annotations

from PySide6.QtCore import QSize, Qt
from PySide6.QtGui import QBrush, QColor, QUndoStack
from PySide6.QtWidgets import (
    QAbstractItemView,
    QFrame,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QPushButton,
    QScrollArea,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from ..core.document.session import GAIN_RANGE, Session
from ..render.curves import band_feedback, band_shares
from .band_slider import BAND_WIDTH, BandSlider
from .names import shown
from .settle import AfterResult
from .undo import LiveDrag, push_state

#: Bands the panel is as wide as; more scroll sideways. The width never follows a clip.
SHOWN_BANDS = 5
PANEL_WIDTH = SHOWN_BANDS * (BAND_WIDTH + 4) + 24


class _BandStrip(QScrollArea):
    """The sliders side by side; as wide as SHOWN_BANDS whatever the clip has."""

    def __init__(self):
        super().__init__()
        self.setWidgetResizable(True)
        self.setFrameShape(QFrame.Shape.NoFrame)
        self.setVerticalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        inner = QWidget()
        self.row = QHBoxLayout(inner)
        self.row.setContentsMargins(0, 0, 0, 0)
        self.row.setSpacing(4)
        self.row.addStretch(1)
        self.setWidget(inner)

    def sizeHint(self) -> QSize:
        return QSize(PANEL_WIDTH, super().sizeHint().height())

    def minimumSizeHint(self) -> QSize:
        # the sliders' own least height (each keeps a usable throw): a fixed floor above it
        # made the whole equalizer scroll on a 1280x800 screen once the contact strip showed
        return QSize(PANEL_WIDTH, self.widget().minimumSizeHint().height())


class QtEqualizerPanel(QWidget):
    def __init__(self, session: Session, undo: QUndoStack, parent: QWidget | None = None):
        super().__init__(parent)
        self.session = session
        self.undo = undo
        self.sliders: dict[str, BandSlider] = {}
        self._drag = LiveDrag(session, undo)
        self._shares_key = None
        self._shares = None  # (rows (K,), shares (K, B)) of the selected joints
        self._shown_selection = None  # what the heading and enabled sliders show
        self.heading = QLabel("Select joints to equalize")
        self.heading.setWordWrap(True)
        self.reset = QPushButton("Reset")
        self.reset.setToolTip("Set every band of the selected joints back to 1")
        self.reset.clicked.connect(self._on_reset)
        top = QHBoxLayout()
        top.addWidget(self.heading, 1)
        top.addWidget(self.reset)
        self.band_strip = _BandStrip()
        self.strip = self.band_strip.row
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.addLayout(top)
        layout.addWidget(self.band_strip, 1)
        session.decomposition_changed.connect(self._rebuild)
        session.selection_changed.connect(self._refresh)
        session.gains_changed.connect(AfterResult(session, self._refresh, self))
        session.clip_changed.connect(self._rebuild)

    # -- building ------------------------------------------------------------------------

    def _rebuild(self) -> None:
        eq = self.session.equalizer
        if eq is None:
            # Computing: the sliders stay, greyed, as placeholders; the dock keeps its look.
            self._refresh()
            return
        if list(eq.bands) == list(self.sliders):  # same bands: no widget churn
            self._show_hz()
            self._refresh()
            return
        for slider in self.sliders.values():
            self.strip.removeWidget(slider)
            slider.deleteLater()
        self.sliders = {}
        for band in eq.bands:
            slider = BandSlider(band, eq.band_hz[band])
            slider.drag_started.connect(self._on_drag_started)
            slider.gain_dragged.connect(lambda g, b=band: self._on_dragged(b, g))
            slider.drag_finished.connect(lambda b=band: self._on_drag_finished(b))
            slider.gain_set.connect(lambda g, b=band: self._on_set(b, g))
            slider.solo_toggled.connect(lambda on, b=band: self._on_flag("soloed", b, on))
            slider.mute_toggled.connect(lambda on, b=band: self._on_flag("muted", b, on))
            self.strip.insertWidget(self.strip.count() - 1, slider)
            self.sliders[band] = slider
        self._show_hz()
        self._refresh()

    def _show_hz(self) -> None:
        """Every band's frequencies to as many figures as all of them fit (3.9–7.8 beside
        0–3.9, not beside 0–3.91)."""
        hz = self.session.equalizer.band_hz
        figures = min(s.hz_figures(hz[band]) for band, s in self.sliders.items())
        for band, slider in self.sliders.items():
            slider.set_hz(hz[band], figures)

    def _refresh(self) -> None:
        self._show_selection()
        state = self.session.state
        for band, slider in self.sliders.items():
            values = self.session.selected_gains(band)
            low, high = min(values), max(values)
            mean = sum(values) / len(values)
            slider.set_gain(mean, mixed=(low, high) if high > low else None)
            slider.set_flags(band in state.soloed, band in state.muted, state.band_audible(band))
        self._show_feedback()

    def _show_selection(self) -> None:
        """Heading and enabled sliders; only when the selection or the bands changed (every
        drag step refreshes the panel)."""
        selected = self.session.selected
        enabled = bool(selected) and self.session.equalizer is not None
        key = (selected, enabled, tuple(self.sliders))
        if key == self._shown_selection:
            return
        self._shown_selection = key
        for slider in self.sliders.values():
            slider.setEnabled(enabled)
        self.reset.setEnabled(enabled)
        if not selected:
            self.heading.setText("Select joints in the tree to equalize them")
        else:
            labels = [shown(self.session.clip, label) for label in selected.labels()]
            first, more = ", ".join(labels[:4]), len(labels) - 4
            self.heading.setText(f"<b>{first}</b>" + (f" and {more} more" if more > 0 else ""))

    def _selection_shares(self):
        """(rows, (K, B) band shares) of the selected joints, once per clip and selection."""
        eq = self.session.equalizer
        key = (id(eq), self.session.selection)
        if key != self._shares_key:
            names = [j for j in self.session.selection if j in eq.joint_names]
            rows = [eq.joint_names.index(j) for j in names]
            shares = [band_shares(eq.components(j)) for j in names]
            self._shares = (rows, shares)
            self._shares_key = key
        return self._shares

    def _show_feedback(self) -> None:
        """Each band's energy in the selection before and after the gains, by its slider."""
        eq = self.session.equalizer
        if eq is None or list(self.sliders) != list(eq.bands):
            return
        rows, shares = self._selection_shares()
        gains, _root = self.session.effective_gains()
        before, after = band_feedback(shares, gains[rows]) if rows else (None, None)
        for b, slider in enumerate(self.sliders.values()):
            slider.meter.set_values(
                0.0 if before is None else float(before[b]),
                0.0 if after is None else float(after[b]),
            )

    # -- editing ---------------------------------------------------------------------------

    def _on_drag_started(self) -> None:
        self._drag.begin()

    def _on_dragged(self, band: str, gain: float) -> None:
        # Live while dragging; the undo step is recorded once, on release.
        self.session.set_state(self.session.with_selected_gain(band, gain))

    def _on_drag_finished(self, band: str) -> None:
        self._drag.end(f"Drag {band}")

    def _on_set(self, band: str, gain: float) -> None:
        if self._drag.dragging:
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
        self.setVerticalHeaderLabels([shown(clip, row) for row in table.rows])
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
