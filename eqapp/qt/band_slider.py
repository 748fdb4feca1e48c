"""One equalizer band: a vertical gain slider with its Hz label, value field, solo and mute."""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QDoubleSpinBox,
    QLabel,
    QSizePolicy,
    QSlider,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from ..core.document.state import GAIN_RANGE
from .bindings import signals_blocked

STEPS = 1000
_MID = STEPS // 2


def position_to_gain(position: int) -> float:
    """Slider steps → gain over GAIN_RANGE (0…3), 1 at the middle, finer around 1 (where
    edits are subtle)."""
    x = (position - _MID) / _MID
    lo, hi = GAIN_RANGE
    span = 1.0 - lo if x < 0 else hi - 1.0
    return float(1.0 + span * (0.35 * x + 0.65 * x**3))


_TABLE_POS = np.arange(STEPS + 1)
_TABLE_GAIN = np.array([position_to_gain(int(p)) for p in _TABLE_POS])


def gain_to_position(gain: float) -> int:
    return round(float(np.interp(gain, _TABLE_GAIN, _TABLE_POS)))


class _ResettableSlider(QSlider):
    reset_requested = Signal()

    def mouseDoubleClickEvent(self, event) -> None:
        self.reset_requested.emit()
        event.accept()


class BandSlider(QWidget):
    """Emits ``drag_started``, ``gain_dragged(g)`` while dragging, ``drag_finished``,
    and ``gain_set(g)`` for one-shot changes (field, keys, double-click reset)."""

    drag_started = Signal()
    gain_dragged = Signal(float)
    drag_finished = Signal()
    gain_set = Signal(float)
    solo_toggled = Signal(bool)
    mute_toggled = Signal(bool)

    def __init__(self, band: str, hz: tuple[float, float], parent: QWidget | None = None):
        super().__init__(parent)
        self.band = band
        self._updating = False
        self.title = QLabel(f"<b>{band}</b>")
        self.title.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.hz = QLabel(_hz_text(hz))
        self.hz.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.hz.setToolTip(f"{band}: {hz[0]:.3g}–{hz[1]:.3g} Hz")
        self.slider = _ResettableSlider(Qt.Orientation.Vertical)
        self.slider.setRange(0, STEPS)
        self.slider.setPageStep(25)
        self.slider.setValue(_MID)
        self.slider.setMinimumHeight(120)
        self.slider.setSizePolicy(QSizePolicy.Policy.Preferred, QSizePolicy.Policy.Expanding)
        self.slider.setToolTip("Drag to boost or cut this band; double-click resets to 1")
        self.slider.setObjectName(f"slider_{band}")
        self.field = QDoubleSpinBox()
        self.field.setRange(*GAIN_RANGE)
        self.field.setDecimals(2)
        self.field.setSingleStep(0.05)
        self.field.setValue(1.0)
        self.field.setKeyboardTracking(False)
        self.solo = _toggle("S", "Solo: hear only this band (and other soloed ones)")
        self.mute = _toggle("M", "Mute: silence this band")
        layout = QVBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        for w in (self.title, self.hz):
            layout.addWidget(w)
        layout.addWidget(self.slider, 1, Qt.AlignmentFlag.AlignHCenter)
        for w in (self.field, self.solo, self.mute):
            layout.addWidget(w, 0, Qt.AlignmentFlag.AlignHCenter)
        self.slider.sliderPressed.connect(self.drag_started)
        self.slider.sliderReleased.connect(self.drag_finished)
        self.slider.valueChanged.connect(self._on_slider)
        self.slider.reset_requested.connect(lambda: self.gain_set.emit(1.0))
        self.field.valueChanged.connect(self._on_field)
        self.solo.toggled.connect(self.solo_toggled)
        self.mute.toggled.connect(self.mute_toggled)

    def set_gain(self, gain: float, mixed: bool = False) -> None:
        """Show ``gain`` without emitting anything (the model is the source of truth)."""
        self._updating = True
        try:
            self.slider.setValue(gain_to_position(gain))
            self.field.setValue(gain)
            self.field.setPrefix("~" if mixed else "")
        finally:
            self._updating = False

    def set_flags(self, solo: bool, mute: bool) -> None:
        with signals_blocked(self.solo, self.mute):
            self.solo.setChecked(solo)
            self.mute.setChecked(mute)

    def gain(self) -> float:
        return float(self.field.value())

    def _on_slider(self, position: int) -> None:
        if self._updating:
            return
        gain = round(position_to_gain(position), 3)
        self._updating = True
        self.field.setValue(gain)
        self._updating = False
        if self.slider.isSliderDown():
            self.gain_dragged.emit(gain)
        else:  # keyboard, wheel or a click on the groove: one step each
            self.gain_set.emit(gain)

    def _on_field(self, value: float) -> None:
        if not self._updating:
            self.gain_set.emit(float(value))


def _toggle(text: str, tip: str) -> QToolButton:
    button = QToolButton()
    button.setText(text)
    button.setCheckable(True)
    button.setToolTip(tip)
    button.setFixedWidth(28)
    return button


def _hz_text(hz: tuple[float, float]) -> str:
    low, high = hz
    return f"0–{high:.3g} Hz" if low <= 0 else f"{low:.3g}–{high:.3g} Hz"
