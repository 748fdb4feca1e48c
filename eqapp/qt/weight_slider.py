"""A band weight of texture or blend: a horizontal slider over [-0.5, 1.5] with its value."""

from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import QHBoxLayout, QLabel, QSlider, QWidget

from ..core.document.operations import WEIGHT_RANGE
from .bindings import signals_blocked

# slider steps per unit of weight: the 0.01 steps its value shows, so a blend's weights
# shown sum to the 1.00 they are (1.025 and -0.025 showed as 1.02 and -0.03)
SCALE = 100


class _ScrollSafeSlider(QSlider):
    """A slider that takes the wheel only once clicked or tabbed to: the weights live in a
    scrolled panel, and a wheel turned to scroll it changed whichever weight passed under
    the pointer."""

    def __init__(self, orientation: Qt.Orientation):
        super().__init__(orientation)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)

    def wheelEvent(self, event) -> None:
        if self.hasFocus():
            super().wheelEvent(event)
        else:
            event.ignore()  # to the scroll area


class WeightSlider(QWidget):
    """Emits ``drag_started``, ``weight_dragged(w)`` while dragging, ``drag_finished``, and
    ``weight_set(w)`` for one-shot changes (keys, wheel, a click on the groove)."""

    drag_started = Signal()
    weight_dragged = Signal(float)
    drag_finished = Signal()
    weight_set = Signal(float)

    def __init__(self, label: str = "", tip: str = "", parent: QWidget | None = None):
        super().__init__(parent)
        self.label = QLabel(label)
        self.label.setToolTip(tip)
        self.slider = _ScrollSafeSlider(Qt.Orientation.Horizontal)
        lo, hi = WEIGHT_RANGE
        self.slider.setRange(round(lo * SCALE), round(hi * SCALE))
        self.slider.setPageStep(SCALE // 10)
        self.slider.setToolTip(tip or "Drag to set this band's weight (−0.5 … 1.5)")
        self.value_label = QLabel("0.00")
        # as wide as the widest value: the groove keeps its length while a drag crosses 0
        self.value_label.setFixedWidth(self.value_label.fontMetrics().horizontalAdvance("-0.50 "))
        self.value_label.setAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
        row = QHBoxLayout(self)
        row.setContentsMargins(0, 0, 0, 0)
        if label:
            row.addWidget(self.label)
        row.addWidget(self.slider, 1)
        row.addWidget(self.value_label)
        self.slider.sliderPressed.connect(self.drag_started)
        self.slider.sliderReleased.connect(self.drag_finished)
        self.slider.valueChanged.connect(self._on_slider)

    def set_weight(self, weight: float, valid: bool = True) -> None:
        """Show ``weight`` without emitting; ``valid`` False paints the value red."""
        with signals_blocked(self.slider):
            self.slider.setValue(round(weight * SCALE))
        self.value_label.setText(f"{weight:.2f}")
        self.value_label.setStyleSheet("" if valid else "color: #c0392b; font-weight: bold")

    def weight(self) -> float:
        return self.slider.value() / SCALE

    def _on_slider(self, position: int) -> None:
        weight = position / SCALE
        self.value_label.setText(f"{weight:.2f}")
        if self.slider.isSliderDown():
            self.weight_dragged.emit(weight)
        else:
            self.weight_set.emit(weight)


def hz_label(band: str, hz: tuple[float, float]) -> str:
    low, high = hz
    span = f"0–{high:.3g} Hz" if low <= 0 else f"{low:.3g}–{high:.3g} Hz"
    return f"{band}  {span}"


def align_labels(sliders) -> None:
    """One label width for a column of sliders, the widest label's: their grooves start
    and end together ("D4 3.75–7.5 Hz" is wider than "A 0–3.75 Hz")."""
    sliders = list(sliders)
    if sliders:
        width = max(s.label.sizeHint().width() for s in sliders)
        for s in sliders:
            s.label.setFixedWidth(width)
