"""Curves of the selected joint: input solid, output dashed (the paper's figure 3), and bands.

Curves are made once per channel layout and then only fed with ``setData``; downsampling
and clip-to-view keep long clips cheap.
"""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QGraphicsItem,
    QHBoxLayout,
    QLabel,
    QVBoxLayout,
    QWidget,
)

from ..core.document.session import Session
from .bindings import signals_blocked

PLAYHEAD_MS = 50
OUTPUT_MS = 50
COLOURS = (
    (230, 90, 70),
    (90, 180, 90),
    (80, 140, 230),
    (200, 160, 40),
    (170, 90, 200),
    (60, 180, 190),
)


def _plot(title: str) -> pg.PlotWidget:
    widget = pg.PlotWidget(background=(250, 250, 250))
    item = widget.getPlotItem()
    item.setTitle(title, color=(40, 40, 40), size="9pt")
    item.showGrid(x=True, y=True, alpha=0.25)
    item.setDownsampling(auto=True, mode="peak")
    item.setClipToView(True)
    item.addLegend(offset=(5, 5), labelTextColor=(40, 40, 40))
    for axis in ("left", "bottom"):
        item.getAxis(axis).setTextPen((60, 60, 60))
    item.setLabel("bottom", "frame")
    return widget


def _pen(colour, style=Qt.PenStyle.SolidLine):
    """One pixel wide: Qt strokes cosmetic 1-px lines, dashed ones too, on a fast path; at
    2 px a slider drag spent 20 ms per repaint of the plot stroking the dashes, now 6."""
    return pg.mkPen(colour, width=1, style=style)


def _cached(curve: pg.PlotDataItem) -> pg.PlotDataItem:
    """Keep the curve's drawing in a pixmap: a moving playhead then repaints one line, not
    thousands of (dashed) segments — that was a quarter of the UI thread during playback."""
    curve.curve.setCacheMode(QGraphicsItem.CacheMode.DeviceCoordinateCache)
    return curve


class _Throttle:
    """Calls ``fn`` at once, then at most once every ``ms`` while calls keep coming; the
    last call is never dropped, only delayed."""

    def __init__(self, parent: QWidget, ms: int, fn):
        self._fn = fn
        self._pending = False
        self._timer = QTimer(parent)
        self._timer.setSingleShot(True)
        self._timer.setInterval(ms)
        self._timer.timeout.connect(self._flush)

    def __call__(self) -> None:
        if self._timer.isActive():
            self._pending = True
            return
        self._fn()
        self._timer.start()

    def _flush(self) -> None:
        if self._pending:
            self._pending = False
            self._fn()
            self._timer.start()


class QtSignalPlots(QWidget):
    def __init__(self, session: Session, parent: QWidget | None = None):
        super().__init__(parent)
        self.session = session
        self.joint: str | None = None
        self.channel_plot = _plot("Channels: input solid, output dashed")
        self.band_plot = _plot("Bands of the filtered signal")
        self.band_plot.setVisible(False)
        self.show_bands = QCheckBox("Show bands")
        self.show_bands.setToolTip("Plot each wavelet band of one component of the joint's signal")
        self.component = QComboBox()
        self.component.setEnabled(False)
        self.title = QLabel("")
        bar = QHBoxLayout()
        bar.addWidget(self.title, 1)
        bar.addWidget(self.show_bands)
        bar.addWidget(self.component)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addLayout(bar)
        layout.addWidget(self.channel_plot, 1)
        layout.addWidget(self.band_plot, 1)
        self.playheads = [
            pg.InfiniteLine(angle=90, pen=pg.mkPen((30, 30, 30), width=1)) for _ in range(2)
        ]
        self.channel_plot.addItem(self.playheads[0])
        self.band_plot.addItem(self.playheads[1])
        self.inputs: list[pg.PlotDataItem] = []
        self.outputs: list[pg.PlotDataItem] = []
        self.band_curves: list[pg.PlotDataItem] = []
        self._frame = 0
        # Repainting the plot costs a few ms on every move of the playhead or new output;
        # while playing or dragging, the plot follows at most 20 times a second.
        self._playhead_throttle = _Throttle(self, PLAYHEAD_MS, self._move_playheads)
        self._output_throttle = _Throttle(self, OUTPUT_MS, self._update_output)
        self.show_bands.toggled.connect(self._on_show_bands)
        self.component.currentIndexChanged.connect(self._update_bands)
        session.selection_changed.connect(self._on_selection)
        session.clip_changed.connect(self._on_selection)
        session.output_changed.connect(self._output_throttle)
        session.decomposition_changed.connect(self._update_bands)
        session.frame_changed.connect(self._on_frame)

    # -- layout of curves ------------------------------------------------------------------

    def _on_selection(self) -> None:
        selection = self.session.plotted_joints()
        self.joint = self._most_moving(selection) if selection else None
        labels = self._channel_labels()
        self._make_curves(labels)
        self.title.setText(f"<b>{self.joint}</b>" if self.joint else "Select a joint to plot it")
        self._update_input()
        self._update_output()
        self._fill_components()

    def _most_moving(self, joints: list[str]) -> str:
        """The first selected joint whose channels move: "Legs" starts with a hip joint
        that CMU files leave at zero, and a flat line shows nothing of an edit."""
        sk = self.session.clip.skeleton
        channels = self.session.clip.channels
        for joint in joints:
            j = sk.index(joint)
            start = sk.channel_starts[j]
            block = channels[:, start : start + len(sk.channels[j])]
            if block.size and np.ptp(block, axis=0).max() > 1e-6:
                return joint
        return joints[0]

    def _channel_labels(self) -> list[str]:
        if self.joint is None:
            return []
        sk = self.session.clip.skeleton
        return list(sk.channels[sk.index(self.joint)])

    def _make_curves(self, labels: list[str]) -> None:
        item = self.channel_plot.getPlotItem()
        for curve in self.inputs + self.outputs:
            item.removeItem(curve)
        self.inputs, self.outputs = [], []
        for k, label in enumerate(labels):
            colour = COLOURS[k % len(COLOURS)]
            unit = "°" if label.endswith("rotation") else ""
            self.inputs.append(_cached(item.plot(pen=_pen(colour), name=f"{label}{unit}")))
            self.outputs.append(_cached(item.plot(pen=_pen(colour, Qt.PenStyle.DashLine))))

    def _columns(self) -> np.ndarray:
        sk = self.session.clip.skeleton
        j = sk.index(self.joint)
        start = sk.channel_starts[j]
        return np.arange(start, start + len(sk.channels[j]))

    def _update_input(self) -> None:
        if self.joint is None:
            return
        data = self.session.clip.channels[:, self._columns()]
        for k, curve in enumerate(self.inputs):
            curve.setData(data[:, k], skipFiniteCheck=True)

    def _update_output(self) -> None:
        output = self.session.output
        if self.joint is None or output is None:
            for curve in self.outputs:
                curve.setData([])
            return
        data = output.channels[:, self._columns()]
        for k, curve in enumerate(self.outputs):
            curve.setData(data[:, k], skipFiniteCheck=True)
        if self.band_plot.isVisible():
            self._update_bands()

    # -- bands -------------------------------------------------------------------------------

    def _on_show_bands(self, on: bool) -> None:
        self.band_plot.setVisible(on)
        self.component.setEnabled(on)
        self._update_bands()

    def _fill_components(self) -> None:
        eq = self.session.equalizer
        with signals_blocked(self.component):
            self.component.clear()
            if eq is not None and self.joint is not None:
                self.component.addItems(list(eq.channel_names(self.joint)))

    def _update_bands(self) -> None:
        item = self.band_plot.getPlotItem()
        eq = self.session.equalizer
        if not self.band_plot.isVisible() or eq is None or self.joint is None:
            return
        if self.component.count() == 0:
            self._fill_components()
        bands = eq.components(self.joint)
        k = max(0, self.component.currentIndex())
        names = list(bands)
        if len(self.band_curves) != len(names):
            for curve in self.band_curves:
                item.removeItem(curve)
            self.band_curves = [
                _cached(item.plot(pen=_pen(COLOURS[i % len(COLOURS)]), name=name))
                for i, name in enumerate(names)
            ]
        for curve, name in zip(self.band_curves, names, strict=True):
            signal = np.asarray(bands[name])
            curve.setData(signal[:, min(k, signal.shape[1] - 1)], skipFiniteCheck=True)

    def _on_frame(self, frame: int) -> None:
        self._frame = frame
        self._playhead_throttle()

    def _move_playheads(self) -> None:
        for line in self.playheads:
            if line.value() != self._frame:
                line.setValue(self._frame)
