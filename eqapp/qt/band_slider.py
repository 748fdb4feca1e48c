"""One equalizer band: a vertical gain slider with its Hz label, value field, solo and mute."""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QLineF, QRectF, Qt, Signal
from PySide6.QtGui import QColor, QPainter
from PySide6.QtWidgets import (
    QAbstractSpinBox,
    QDoubleSpinBox,
    QHBoxLayout,
    QLabel,
    QSizePolicy,
    QSlider,
    QStyle,
    QStyleOptionSlider,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from ..core.document.state import GAIN_RANGE
from .bindings import signals_blocked

STEPS = 1000
_MID = STEPS // 2
#: Gains the scale beside each slider marks (the scale is not linear: finer around 1).
TICK_GAINS = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0)
#: Width of one band's column: constant, so the dock does not change width from clip to clip.
BAND_WIDTH = 58
#: What each kind of band holds, for tooltips.
BAND_HELP = {
    "A": "A (approximation): the slow part of the motion, below the detail bands: "
    "the stride and the big swings",
    "D": "D{n} (detail {n}): one octave of faster motion; D1 is the finest (jitter, "
    "impacts), higher numbers are slower (style, bounce)",
}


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


def band_help(band: str) -> str:
    """One sentence on what ``band`` ("A", "D1", ...) holds."""
    if band == "A":
        return BAND_HELP["A"]
    return BAND_HELP["D"].format(n=band[1:])


class _ResettableSlider(QSlider):
    reset_requested = Signal()

    def mouseDoubleClickEvent(self, event) -> None:
        self.reset_requested.emit()
        event.accept()

    def tick_y(self, gain: float) -> float:
        """Pixel row of the handle's centre at ``gain``."""
        top, span, handle = self._track()
        offset = QStyle.sliderPositionFromValue(0, STEPS, gain_to_position(gain), span, True)
        return top + offset + handle / 2.0

    def _track(self) -> tuple[int, int, int]:
        """(groove top, travel, handle height) in pixels, asked of the style once per size:
        the ticks are painted on every move of the handle, and asking cost ~8 style calls
        per tick."""
        size = (self.width(), self.height())
        if getattr(self, "_track_size", None) != size:
            option = QStyleOptionSlider()
            self.initStyleOption(option)
            style, cc = self.style(), QStyle.ComplexControl.CC_Slider
            groove = style.subControlRect(cc, option, QStyle.SubControl.SC_SliderGroove, self)
            handle = style.subControlRect(cc, option, QStyle.SubControl.SC_SliderHandle, self)
            self._track_geometry = (
                groove.top(),
                groove.height() - handle.height(),
                handle.height(),
            )
            self._track_size = size
        return self._track_geometry

    def _ticks(self) -> list[QLineF]:
        """The tick marks on both sides, made once per size: the slider repaints on every
        step of a drag."""
        size = (self.width(), self.height())
        if getattr(self, "_ticks_size", None) != size:
            lines = []
            for gain in TICK_GAINS:
                y = self.tick_y(gain)
                length = 7 if gain in (0.0, 1.0, 2.0, 3.0) else 4
                lines.append(QLineF(0, y, length, y))
                lines.append(QLineF(self.width() - length, y, self.width(), y))
            self._tick_lines, self._ticks_size = lines, size
        return self._tick_lines

    def paintEvent(self, event) -> None:
        super().paintEvent(event)
        painter = QPainter(self)
        painter.setPen(QColor(90, 90, 90))
        painter.drawLines(self._ticks())
        painter.end()


class EnergyMeter(QWidget):
    """Two thin bars: the band's share of the selection's motion before (grey) and after
    the gains (colour), on one scale; the figures are in the tooltip."""

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.before = self.after = 0.0
        self.setFixedHeight(12)
        self.setToolTip("Band energy of the selected joints: grey before, colour after the gains")

    def set_values(self, before: float, after: float) -> None:
        if (before, after) == (self.before, self.after):
            return
        self.before, self.after = before, after
        self.setToolTip(
            f"Share of the selected joints' motion in this band: {100 * before:.0f} % in the "
            f"original, {100 * after:.0f} % after the gains (grey: before, colour: after)"
        )
        self.update()

    def paintEvent(self, _event) -> None:
        painter = QPainter(self)
        w, h = self.width(), self.height()
        painter.fillRect(0, 0, w, h, QColor(235, 235, 235))
        for row, (value, colour) in enumerate(
            ((self.before, QColor(150, 150, 150)), (self.after, QColor(235, 120, 40)))
        ):
            # On an amplitude scale (square root of the energy share), so a detail band
            # with 2 % of the energy still shows; all of the energy fills the bar.
            length = min(1.0, float(np.sqrt(max(value, 0.0)))) * w
            painter.fillRect(QRectF(0, 1 + row * h / 2, length, h / 2 - 1), colour)
        painter.end()


class GainScale(QWidget):
    """The gain figures beside a slider, at the heights the (non-linear) slider puts them."""

    def __init__(self, slider: _ResettableSlider, parent: QWidget | None = None):
        super().__init__(parent)
        self.slider = slider
        self.setFixedWidth(18)
        self.setSizePolicy(QSizePolicy.Policy.Fixed, QSizePolicy.Policy.Expanding)

    def paintEvent(self, _event) -> None:
        painter = QPainter(self)
        font = painter.font()
        font.setPointSizeF(max(6.0, font.pointSizeF() * 0.75))
        painter.setFont(font)
        painter.setPen(QColor(90, 90, 90))
        for gain in (0.0, 1.0, 2.0, 3.0):
            y = self.slider.y() - self.y() + self.slider.tick_y(gain)
            rect = QRectF(0, y - 7, self.width() - 2, 14)
            align = Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter
            painter.drawText(rect, align, f"{gain:g}")
        painter.end()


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
        self.mixed: tuple[float, float] | None = None
        self.audible = True
        self.setFixedWidth(BAND_WIDTH)
        self.title = QLabel(f"<b>{band}</b>")
        self.title.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.title.setToolTip(band_help(band))
        self.hz = QLabel()
        self.hz.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.set_hz(hz)
        self.slider = _ResettableSlider(Qt.Orientation.Vertical)
        self.slider.setRange(0, STEPS)
        self.slider.setPageStep(25)
        self.slider.setValue(_MID)
        self.slider.setMinimumHeight(100)
        self.slider.setSizePolicy(QSizePolicy.Policy.Preferred, QSizePolicy.Policy.Expanding)
        self.slider.setToolTip("Drag to boost or cut this band; double-click resets to 1")
        self.slider.setObjectName(f"slider_{band}")
        self.field = QDoubleSpinBox()
        self.field.setRange(*GAIN_RANGE)
        self.field.setDecimals(2)
        self.field.setSingleStep(0.05)
        self.field.setValue(1.0)
        self.field.setKeyboardTracking(False)
        self.field.setButtonSymbols(QAbstractSpinBox.ButtonSymbols.NoButtons)
        self.field.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.field.setFixedWidth(BAND_WIDTH - 6)
        self.field.setToolTip("Gain of this band: type a value (0–3)")
        self.solo = _toggle("S", "Solo: hear only this band (and other soloed ones)", "solo")
        self.mute = _toggle("M", "Mute: silence this band", "mute")
        self.scale = GainScale(self.slider)
        self.meter = EnergyMeter()
        column = QHBoxLayout()
        column.setContentsMargins(0, 0, 0, 0)
        column.setSpacing(0)
        column.addWidget(self.scale)
        column.addWidget(self.slider, 1)
        flags = QHBoxLayout()
        flags.setContentsMargins(0, 0, 0, 0)
        flags.setSpacing(2)
        flags.addWidget(self.solo)
        flags.addWidget(self.mute)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(1, 2, 1, 2)
        layout.setSpacing(3)
        for w in (self.title, self.hz, self.meter):
            layout.addWidget(w)
        layout.addLayout(column, 1)
        layout.addWidget(self.field, 0, Qt.AlignmentFlag.AlignHCenter)
        layout.addLayout(flags)
        self.slider.sliderPressed.connect(self.drag_started)
        self.slider.sliderReleased.connect(self.drag_finished)
        self.slider.valueChanged.connect(self._on_slider)
        self.slider.reset_requested.connect(lambda: self.gain_set.emit(1.0))
        self.field.valueChanged.connect(self._on_field)
        self.solo.toggled.connect(self.solo_toggled)
        self.mute.toggled.connect(self.mute_toggled)

    def set_gain(self, gain: float, mixed: tuple[float, float] | None = None) -> None:
        """Show ``gain`` without emitting anything (the model is the source of truth).

        ``mixed`` is the (lowest, highest) gain when the selected joints differ: the field
        then reads "≈mean" (its tooltip gives the range) and the slider sits at ``gain``,
        their mean; a new value sets them all alike."""
        position = gain_to_position(gain)
        shown = self.slider.value() == position and self.field.value() == round(gain, 2)
        if shown and mixed == self.mixed:
            return  # a drag step refreshes every band; most show what they showed
        self._updating = True
        try:
            self.slider.setValue(position)
            self.field.setValue(gain)
            if mixed is None:
                self.field.setPrefix("")
                self.field.setToolTip("Gain of this band: type a value (0–3)")
            else:
                low, high = mixed
                self.field.setPrefix("≈")
                self.field.setToolTip(
                    f"Mixed: the selected joints hold {low:.2f}–{high:.2f} (mean {gain:.2f}); "
                    "a new value sets them all"
                )
            self.mixed = mixed
        finally:
            self._updating = False

    def set_flags(self, solo: bool, mute: bool, audible: bool = True) -> None:
        """Solo/mute checks, and the band greyed out when it is not heard (muted, or
        another band is soloed)."""
        if (self.solo.isChecked(), self.mute.isChecked()) != (solo, mute):
            with signals_blocked(self.solo, self.mute):
                self.solo.setChecked(solo)
                self.mute.setChecked(mute)
        if audible != self.audible:
            self.audible = audible
            for label in (self.title, self.hz, self.field):
                label.setStyleSheet("" if audible else SILENT_STYLE)
            self.title.setText(f"<b>{self.band}</b>" if audible else f"<s>{self.band}</s>")

    def set_hz(self, hz: tuple[float, float], figures: int | None = None) -> None:
        """Show ``hz`` to ``figures`` significant figures (None: as many as fit, 3 or 2)."""
        self.hz.setText(_hz_text(hz, figures or self.hz_figures(hz)))
        self.hz.setToolTip(f"{self.band}: {hz[0]:.3g}–{hz[1]:.3g} Hz. {band_help(self.band)}")

    def hz_figures(self, hz: tuple[float, float]) -> int:
        """3, or 2 where three are wider than the column: 125 fps gives 3.91–7.81, which was
        cut at both edges (the tooltip keeps three)."""
        metrics = self.hz.fontMetrics()
        top = _hz_text(hz, 3).splitlines()[0]
        return 3 if metrics.horizontalAdvance(top) <= BAND_WIDTH - 4 else 2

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


#: Solo on: yellow; mute on: red, as on a mixing desk, so "on" reads at a glance.
TOGGLE_STYLE = {
    "solo": "QToolButton:checked { background: #f2c230; color: black; font-weight: bold;"
    " border: 1px solid #9a7a10; border-radius: 3px; }",
    "mute": "QToolButton:checked { background: #d9453a; color: white; font-weight: bold;"
    " border: 1px solid #8a2018; border-radius: 3px; }",
}
#: A band that is not heard: its labels and field greyed.
SILENT_STYLE = "color: #a8a8a8;"


def _toggle(text: str, tip: str, kind: str) -> QToolButton:
    button = QToolButton()
    button.setText(text)
    button.setCheckable(True)
    button.setToolTip(tip)
    button.setFixedWidth(26)
    button.setStyleSheet(TOGGLE_STYLE[kind])
    return button


def _hz_text(hz: tuple[float, float], figures: int) -> str:
    """Two short lines, so every band's column is as narrow as the widest figure."""
    low, high = ("0" if f <= 0 else f"{f:.{figures}g}" for f in hz)
    return f"{low}–{high}\nHz"
