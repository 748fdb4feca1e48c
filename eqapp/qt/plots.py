"""Curves of the selected joint: input solid, output dashed (the paper's figure 3), and bands.

Rotations (degrees, unwrapped) and positions (file units) have a plot each, with their unit
on the axis; legends sit in the bar above the plots, never over a curve. Bands are drawn
in lanes, each scaled to its own peak, so D1 reads beside A.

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
    QSizePolicy,
    QSplitter,
    QVBoxLayout,
    QWidget,
)

from ..core.document.session import Session
from ..render.curves import band_lanes, unwrap_degrees, unwrap_like
from .band_slider import band_help
from .bindings import signals_blocked
from .names import shown
from .settle import LIVE_EVERY_MS

PLAYHEAD_MS = 50
OUTPUT_MS = 50
#: Room the y range leaves above and below the curves (a share of their span): a slider
#: drag that grows them a little keeps the axes as they are instead of re-fitting them,
#: and re-generating their ticks, on every step.
Y_HEADROOM = 0.12
COLOURS = (
    (230, 90, 70),
    (90, 180, 90),
    (80, 140, 230),
    (200, 160, 40),
    (170, 90, 200),
    (60, 180, 190),
)


class _FrameAxis(pg.AxisItem):
    """Ticks on whole frames only: a 3-frame clip's axis read 0, 0.5, 1, 1.5."""

    def tickValues(self, minVal, maxVal, size):
        levels = [
            (gap, ticks) for gap, ticks in super().tickValues(minVal, maxVal, size) if gap >= 1
        ]
        if levels:
            return levels
        return [(1.0, [float(f) for f in range(int(np.ceil(minVal)), int(np.floor(maxVal)) + 1)])]


def _feed(curve: pg.PlotDataItem, y: np.ndarray) -> None:
    """``curve`` drawn through ``y``, one value a frame; a 1-frame clip's value as a short
    level line across its frame (a single point draws nothing)."""
    if len(y) == 1:
        curve.setData([-0.3, 0.3], np.repeat(y, 2), skipFiniteCheck=True)
    else:
        curve.setData(y, skipFiniteCheck=True)


def _plot(title: str) -> pg.PlotWidget:
    widget = pg.PlotWidget(background=(250, 250, 250), axisItems={"bottom": _FrameAxis("bottom")})
    item = widget.getPlotItem()
    if title:
        item.setTitle(title, color=(40, 40, 40), size="9pt")
    item.showGrid(x=True, y=True, alpha=0.25)
    item.setDownsampling(auto=True, mode="peak")
    item.setClipToView(True)
    # The plots fit their own ranges (QtSignalPlots._fit_x/_fit_y): pyqtgraph's auto range
    # re-fits on every new curve, before the paint, and asks for a second paint when the
    # range moved — two repaints and new axis ticks per slider step.
    box = item.getViewBox()
    box.disableAutoRange()
    # A fixed range means no range change when the plot is shown or resized, and the
    # curves' downsampling stayed as chosen for the old width (a hidden plot's: jagged).
    box.sigResized.connect(lambda _box, item=item: _redisplay(item))
    for axis in ("left", "bottom"):
        item.getAxis(axis).setTextPen((60, 60, 60))
    item.setLabel("bottom", "frame")
    return widget


def _redisplay(item: pg.PlotItem) -> None:
    """Each curve of ``item`` downsampled afresh for the plot's present size."""
    for curve in item.listDataItems():
        curve.viewRangeChanged()


def _data_span(arrays) -> tuple[float, float] | None:
    """(lowest, highest) finite value of ``arrays`` (each (F,)), None when there is none."""
    lows, highs = [], []
    for a in arrays:
        a = np.asarray(a, dtype=np.float64)
        a = a[np.isfinite(a)]
        if a.size:
            lows.append(a.min())
            highs.append(a.max())
    return (float(min(lows)), float(max(highs))) if lows else None


def y_range_for(span: tuple[float, float], shown: tuple[float, float]) -> tuple | None:
    """The y range to set for curves spanning ``span`` while ``shown`` is on screen, or None
    to keep it: kept while it holds the curves and is at most twice as tall as they need."""
    lo, hi = span
    room = max(hi - lo, 1e-6 * max(1.0, abs(lo), abs(hi)))
    want = (lo - Y_HEADROOM * room, hi + Y_HEADROOM * room)
    s_lo, s_hi = shown
    holds = s_lo <= lo and hi <= s_hi
    if holds and (s_hi - s_lo) <= 2.0 * (want[1] - want[0]):
        return None
    return want


def _swatches(entries: list[tuple[str, tuple]], note: str = "") -> str:
    """A one-line legend as rich text: a coloured bar and a name per curve."""
    parts = [
        f"<span style='color: rgb{colour}'>&#9644;</span>&nbsp;{name.replace(' ', '&nbsp;')}"
        for name, colour in entries
    ]
    # Entries, and the note's clauses, apart by a breaking space: a narrow plot wraps the
    # legend between them rather than clipping an unbreakable note at its edge.
    clauses = ", ".join(c.replace(" ", "&nbsp;") for c in note.split(", "))
    return "&nbsp; ".join(parts) + (f"&nbsp; <i>{clauses}</i>" if note else "")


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
        self.ms = ms
        self._fn = fn
        self._pending = False
        self._timer = QTimer(parent)
        self._timer.setSingleShot(True)
        self._timer.timeout.connect(self._flush)

    def __call__(self) -> None:
        if self._timer.isActive():
            self._pending = True
            return
        self._fn()
        self._timer.start(self.ms)

    def _flush(self) -> None:
        if self._pending:
            self._pending = False
            self._fn()
            self._timer.start(self.ms)


class QtSignalPlots(QWidget):
    def __init__(self, session: Session, parent: QWidget | None = None):
        super().__init__(parent)
        self.session = session
        self.joint: str | None = None
        self.channel_plot = _plot("")
        self.channel_plot.setLabel("left", "rotation (°)")
        # "frame" alone under the axes: a 1024-px window cut the longer label; the legend
        # says which line is which.
        self.position_plot = _plot("")
        self.position_plot.setXLink(self.channel_plot)
        self.band_plot = _plot("")
        self.band_plot.setXLink(self.channel_plot)
        self.band_plot.setVisible(False)
        self.show_bands = QCheckBox("Show bands")
        self.show_bands.setToolTip(
            "Plot each wavelet band of one component of the joint's filtered signal, "
            "each in its own lane. " + band_help("A") + ". " + band_help("D1")
        )
        self.component = QComboBox()
        self.component.setVisible(False)  # an empty box beside "Show bands" read as broken
        self.component.setToolTip(
            "Which component of the signal the bands show: rotvec.x/y/z are the rotation "
            "as a vector (the axis times the angle) around the joint's mean pose"
        )
        self.title = QLabel("")
        self.legend = QLabel("")
        self.legend.setToolTip("Solid: the input clip; dashed: the edited output")
        self.band_legend = QLabel("")
        self.band_legend.setVisible(False)
        for label in (self.legend, self.band_legend):  # never what sets the window's width
            label.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
            label.setMinimumWidth(40)
            label.setWordWrap(True)
        self.band_legend.setToolTip(
            "Bands, each scaled to its own lane; the figures are each band's peak"
        )
        self.placeholder = QLabel("Open a clip (Ctrl+O) and select a joint to see its curves")
        self.placeholder.setAlignment(Qt.AlignmentFlag.AlignCenter)
        bar = QHBoxLayout()
        bar.addWidget(self.title)
        bar.addWidget(self.legend, 1)
        bar.addWidget(self.show_bands)
        bar.addWidget(self.component)
        column = QWidget()
        stack = QVBoxLayout(column)
        stack.setContentsMargins(0, 0, 0, 0)
        stack.setSpacing(0)
        stack.addWidget(self.channel_plot, 1)
        stack.addWidget(self.position_plot, 1)
        bands = QWidget()
        band_column = QVBoxLayout(bands)
        band_column.setContentsMargins(0, 0, 0, 0)
        band_column.addWidget(self.band_legend)
        band_column.addWidget(self.band_plot, 1)
        self.bands_box = bands
        bands.setVisible(False)
        # Side by side: stacked under the channels the bands squashed both plots flat.
        self.split = QSplitter(Qt.Orientation.Horizontal)
        self.split.addWidget(column)
        self.split.addWidget(bands)
        self.split.setChildrenCollapsible(False)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addLayout(bar)
        layout.addWidget(self.split, 1)
        layout.addWidget(self.placeholder, 1)
        self.playheads = [
            pg.InfiniteLine(angle=90, pen=pg.mkPen((30, 30, 30), width=1)) for _ in range(3)
        ]
        for plot, line in zip(
            (self.channel_plot, self.position_plot, self.band_plot), self.playheads, strict=True
        ):
            plot.addItem(line)
        self.inputs: list[pg.PlotDataItem] = []
        self.outputs: list[pg.PlotDataItem] = []
        self.band_curves: list[pg.PlotDataItem] = []
        self._rotation_columns: list[bool] = []
        self._unwrapped_input: np.ndarray | None = None
        self._frame = 0
        self._user_range = False  # the user zoomed or panned a plot: stop fitting it
        self._refit = True
        for plot in (self.channel_plot, self.position_plot):
            plot.getViewBox().sigRangeChangedManually.connect(self._on_user_range)
        # Repainting the plot costs a few ms on every move of the playhead or new output;
        # while playing or dragging, the plot follows at most 20 times a second.
        self._playhead_throttle = _Throttle(self, PLAYHEAD_MS, self._move_playheads)
        self._output_throttle = _Throttle(self, OUTPUT_MS, self._update_output)
        session.live_changed.connect(
            lambda live: setattr(self._output_throttle, "ms", LIVE_EVERY_MS if live else OUTPUT_MS)
        )
        self.show_bands.toggled.connect(self._on_show_bands)
        self.component.currentIndexChanged.connect(self._update_bands)
        session.selection_changed.connect(self._on_selection)
        session.clip_changed.connect(self._on_selection)
        # After the 3D view's paint, not before it: the view asked for its paint (a zero
        # timer) when the same output arrived, and a new result shows there first.
        self._after_paint = QTimer(self)
        self._after_paint.setSingleShot(True)
        self._after_paint.setInterval(0)
        self._after_paint.timeout.connect(self._output_throttle)
        session.output_changed.connect(lambda: self._after_paint.start())
        session.decomposition_changed.connect(self._update_bands)
        session.frame_changed.connect(self._on_frame)
        self._on_selection()

    # -- layout of curves ------------------------------------------------------------------

    def _on_selection(self) -> None:
        clip = self.session.clip
        self.joint = self.session.plotted_joint()
        self.split.setVisible(self.joint is not None)
        self.placeholder.setVisible(self.joint is None)
        self.placeholder.setText(
            "Open a clip (Ctrl+O) to see its curves"
            if clip is None
            else "Select a joint (in the tree or the 3D view) to see its curves"
        )
        labels = self._channel_labels()
        self._make_curves(labels)
        self.title.setText(f"<b>{shown(self.session.clip, self.joint)}</b>" if self.joint else "")
        self._user_range = False
        self._refit = True  # a new joint's curves: fitted afresh, not only when outgrown
        for plot in (self.channel_plot, self.position_plot):
            plot.getViewBox().disableAutoRange()  # the "A" button's fit ends with the joint
        self._update_input()
        self._update_output()
        self._fill_components()
        self._fit_x()

    def _channel_labels(self) -> list[str]:
        if self.joint is None:
            return []
        sk = self.session.clip.skeleton
        return list(sk.channels[sk.index(self.joint)])

    def _make_curves(self, labels: list[str]) -> None:
        plots = {True: self.channel_plot.getPlotItem(), False: self.position_plot.getPlotItem()}
        for curve in self.inputs + self.outputs:
            for item in plots.values():
                item.removeItem(curve)  # a no-op on the plot that does not hold it
        self.inputs, self.outputs = [], []
        self._rotation_columns = [label.lower().endswith("rotation") for label in labels]
        for k, label in enumerate(labels):
            colour = COLOURS[k % len(COLOURS)]
            item = plots[self._rotation_columns[k]]
            self.inputs.append(_cached(item.plot(pen=_pen(colour), name=label)))
            self.outputs.append(_cached(item.plot(pen=_pen(colour, Qt.PenStyle.DashLine))))
        has_positions = not all(self._rotation_columns)
        self.position_plot.setVisible(has_positions)
        self.channel_plot.setVisible(any(self._rotation_columns) or not labels)
        units = self.session.units
        unit = units.unit if units is not None else "file units"
        self.position_plot.setLabel("left", f"position ({unit})")
        entries = [
            (
                label[0] + label[1:].replace("rotation", " rot").replace("position", " pos"),
                COLOURS[k % len(COLOURS)],
            )
            for k, label in enumerate(labels)
        ]
        self.legend.setText(_swatches(entries, "solid: input, dashed: output") if labels else "")

    def _joint_channels(self, motion) -> np.ndarray:
        """(F, k) the shown joint's channels of ``motion``: only that joint's columns are
        computed (an equalizer result's Euler channels are built on demand; the whole body's
        on the UI thread cost more than the rest of a plot update)."""
        return motion.joint_channels([motion.skeleton.index(self.joint)])

    def _display(self, data: np.ndarray, reference: np.ndarray | None) -> np.ndarray:
        """(F, k) channels as drawn: rotation columns unwrapped (on the input's branch)."""
        rot = np.array(self._rotation_columns, dtype=bool)
        if not rot.any():
            return data
        out = np.array(data, dtype=np.float64)
        if reference is None:
            out[:, rot] = unwrap_degrees(data[:, rot])
        else:
            out[:, rot] = unwrap_like(data[:, rot], reference[:, rot])
        return out

    def _update_input(self) -> None:
        if self.joint is None:
            self._unwrapped_input = None
            return
        data = self._display(self._joint_channels(self.session.clip), None)
        self._unwrapped_input = data
        for k, curve in enumerate(self.inputs):
            _feed(curve, data[:, k])

    def _update_output(self) -> None:
        output = self.session.output
        if output is None and self.joint is not None and self.session.result is not None:
            return  # a long result let go while the next computes: its curves stay drawn
        if self.joint is None or output is None:
            for curve in self.outputs:
                curve.setData([])
            if self._unwrapped_input is not None:
                self._fit_y(self._unwrapped_input[:0])
            return
        data = self._display(self._joint_channels(output), self._unwrapped_input)
        for k, curve in enumerate(self.outputs):
            _feed(curve, data[:, k])
        self._fit_y(data)
        if self.band_plot.isVisible():
            self._update_bands()

    # -- ranges --------------------------------------------------------------------------

    def _on_user_range(self, *_args) -> None:
        self._user_range = True

    def _fit_x(self) -> None:
        clip = self.session.clip
        if clip is None or self._user_range:
            return
        self.channel_plot.setXRange(0, max(1, clip.n_frames - 1), padding=0.01)

    def _fit_y(self, output: np.ndarray) -> None:
        """Each plot's y range to hold its input and output curves (``output`` (F, k) as
        drawn), changed only when they outgrow it (see :func:`y_range_for`)."""
        if self._user_range or self._unwrapped_input is None:
            return
        rot = np.array(self._rotation_columns, dtype=bool)
        for plot, columns in ((self.channel_plot, rot), (self.position_plot, ~rot)):
            vb = plot.getViewBox()
            if not columns.any() or any(vb.autoRangeEnabled()):
                continue  # no curves, or the user asked pyqtgraph to fit ("A" button)
            span = _data_span([*self._unwrapped_input[:, columns].T, *output[:, columns].T])
            if span is None:
                continue
            shown = (np.inf, -np.inf) if self._refit else tuple(vb.viewRange()[1])
            want = y_range_for(span, shown)
            if want is not None:
                vb.setYRange(*want, padding=0.0)
        self._refit = False

    # -- bands -------------------------------------------------------------------------------

    def _on_show_bands(self, on: bool) -> None:
        self.bands_box.setVisible(on)
        self.band_plot.setVisible(on)
        self.band_legend.setVisible(on)
        self.component.setVisible(on)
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
        component = self.component.currentText() or ""
        scale, unit = _component_unit(component, self.session.units)
        signals = {}
        for name in names:
            signal = np.asarray(bands[name])
            signals[name] = scale * signal[:, min(k, signal.shape[1] - 1)]
        lanes, ticks, peaks = band_lanes(signals)
        for curve, name in zip(self.band_curves, names, strict=True):
            curve.setData(lanes[name], skipFiniteCheck=True)
        item.getAxis("left").setTicks([ticks, []])
        item.setYRange(-0.5, len(names) - 0.5, padding=0.02)
        entries = [
            (f"{name} ±{peaks[name]:.3g}{unit}", COLOURS[i % len(COLOURS)])
            for i, name in enumerate(names)
        ]
        self.band_legend.setText(_swatches(entries))

    def _on_frame(self, frame: int) -> None:
        self._frame = frame
        self._playhead_throttle()

    def _move_playheads(self) -> None:
        for line in self.playheads:
            if line.value() != self._frame:
                line.setValue(self._frame)


def _component_unit(component: str, units) -> tuple[float, str]:
    """(factor, unit) to show a band of ``component``: rotation vectors in degrees, Euler
    angles in degrees, positions in the file's unit."""
    name = component.lower()
    if name.startswith("rotvec"):
        return float(np.degrees(1.0)), "°"
    if name.endswith("rotation"):
        return 1.0, "°"
    return 1.0, f" {units.unit}" if units is not None else ""
