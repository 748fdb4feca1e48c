"""Time-warp pins: the reference and the other clip as two timelines, one above the other, the
corresponding times drawn as lines between them. Drag a pin's end along its timeline,
double-click to add one, right-click to delete; Suggest runs dynamic time warping off the UI
thread and fills the pins. Where the other clip is compressed (h' > 1, samples dropped and the
clip low-passed first) its timeline is shaded."""

from __future__ import annotations

import threading
from dataclasses import replace
from itertools import pairwise

import numpy as np
from PySide6.QtCore import QPointF, QRectF, Qt, Signal
from PySide6.QtGui import QColor, QPainter, QPen
from PySide6.QtWidgets import QHBoxLayout, QLabel, QPushButton, QSizePolicy, QVBoxLayout, QWidget

from ..core.document import stack
from ..core.document.operations import BASE, Blend, Texture
from .settle import AfterResult

MARGIN = 16
TRACK = 14  # timeline bar height
GRAB = 7  # pixels from a pin end that pick it


def compressed_spans(pairs, n_ref: int) -> list[tuple[float, float, float]]:
    """(t_ref start, end, slope) of the segments where h' > 1: the other clip compressed."""
    arr = np.asarray(pairs, dtype=float)
    out = []
    for (a0, b0), (a1, b1) in pairwise(arr):
        slope = (b1 - b0) / (a1 - a0)
        if slope > 1.0 + 1e-9:
            out.append((a0, min(a1, n_ref - 1), slope))
    return out


def moved_pair(pairs, index: int, track: int, value: float, n_ref: int, n_other: int):
    """``pairs`` with pin ``index``'s time on ``track`` (0 reference, 1 other) at ``value``,
    kept strictly between its neighbours so the warp stays monotone."""
    pairs = [list(p) for p in pairs]
    top = (n_ref - 1, n_other - 1)[track]
    lo = pairs[index - 1][track] + 1 if index > 0 else 0
    hi = pairs[index + 1][track] - 1 if index + 1 < len(pairs) else top
    pairs[index][track] = float(round(min(hi, max(lo, value))))
    return tuple((a, b) for a, b in pairs)


class PinsView(QWidget):
    """The two timelines and the pins; emits ``drag_started``, ``pins_dragged(pairs)``,
    ``drag_finished``, ``pins_set(pairs)``."""

    drag_started = Signal()
    pins_dragged = Signal(object)
    drag_finished = Signal()
    pins_set = Signal(object)

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.setMinimumHeight(110)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)
        self.setToolTip("Drag a pin's end; double-click adds a pin; right-click deletes one")
        self.pairs: tuple = ()
        self.n_ref = self.n_other = 1
        self.names = ("reference", "other")
        self._grab: tuple[int, int] | None = None
        self.frame = 0  # the playhead, on the reference

    def set_frame(self, frame: int) -> None:
        self.frame = frame
        self.update()

    def show_pins(self, pairs, n_ref: int, n_other: int, names) -> None:
        self.pairs, self.n_ref, self.n_other, self.names = tuple(pairs), n_ref, n_other, names
        self.update()

    # -- geometry -----------------------------------------------------------------------------

    def _track_y(self, track: int) -> float:
        return MARGIN + 12 if track == 0 else self.height() - MARGIN - TRACK

    def _span(self) -> int:
        """Both timelines on one scale of frames, so a stretch looks like one."""
        return max(self.n_ref - 1, self.n_other - 1, 1)

    def _x(self, t: float, _track: int) -> float:
        return MARGIN + (self.width() - 2 * MARGIN) * t / self._span()

    def _t(self, x: float, _track: int) -> float:
        return (x - MARGIN) / max(self.width() - 2 * MARGIN, 1) * self._span()

    def end_point(self, index: int, track: int) -> QPointF:
        """Where pin ``index`` meets timeline ``track`` (for tests and the mouse)."""
        y = self._track_y(track) + (TRACK if track == 0 else 0)
        return QPointF(self._x(self.pairs[index][track], track), y)

    def _pick(self, pos: QPointF) -> tuple[int, int] | None:
        for k in range(len(self.pairs)):
            for track in (0, 1):
                p = self.end_point(k, track)
                if abs(p.x() - pos.x()) <= GRAB and abs(p.y() - pos.y()) <= TRACK + GRAB:
                    return k, track
        return None

    # -- painting -----------------------------------------------------------------------------

    def paintEvent(self, _event) -> None:
        p = QPainter(self)
        p.setRenderHint(QPainter.RenderHint.Antialiasing)
        p.fillRect(self.rect(), QColor(250, 250, 250))
        for track, n in ((0, self.n_ref), (1, self.n_other)):
            y = self._track_y(track)
            rect = QRectF(MARGIN, y, self._x(n - 1, track) - MARGIN, TRACK)
            p.fillRect(rect, QColor(205, 215, 230))
            p.setPen(QColor(60, 60, 60))
            label_y = y - 3 if track == 0 else y + TRACK + 12
            p.drawText(QPointF(MARGIN, label_y), f"{self.names[track]} · {n} frames")
        if len(self.pairs) > 1:
            self._paint_compression(p)
            self._paint_playhead(p)
        for k in range(len(self.pairs)):
            top, bottom = self.end_point(k, 0), self.end_point(k, 1)
            pen = QPen(QColor(40, 90, 200), 2 if self._grab and self._grab[0] == k else 1)
            p.setPen(pen)
            p.drawLine(top, bottom)
            p.setBrush(QColor(40, 90, 200))
            p.drawEllipse(top, 4, 4)
            p.drawEllipse(bottom, 4, 4)
        p.end()

    def _paint_playhead(self, p: QPainter) -> None:
        """The frame playing, and the other clip's frame the warp shows against it."""
        ref, other = zip(*self.pairs, strict=True)
        h = float(np.interp(self.frame, ref, other))
        top = QPointF(self._x(self.frame, 0), self._track_y(0))
        bottom = QPointF(self._x(h, 1), self._track_y(1) + TRACK)
        p.setPen(QPen(QColor(230, 120, 20), 2, Qt.PenStyle.DashLine))
        p.drawLine(top, bottom)
        p.setPen(QColor(150, 40, 30))
        right = self.width() - MARGIN
        label = "red: compressed (low-passed first)"
        p.drawText(QRectF(right - 260, self.height() - MARGIN + 2, 260, 14),
                   int(Qt.AlignmentFlag.AlignRight), label)  # fmt: skip

    def _paint_compression(self, p: QPainter) -> None:
        """The other clip's stretches that play faster than recorded, shaded red."""
        y = self._track_y(1)
        ref, other = zip(*self.pairs, strict=True)
        for a0, a1, slope in compressed_spans(self.pairs, self.n_ref):
            h0, h1 = np.interp(a0, ref, other), np.interp(a1, ref, other)
            x0, x1 = self._x(h0, 1), self._x(h1, 1)
            alpha = int(min(230, 120 + 110 * (slope - 1.0)))
            p.fillRect(QRectF(x0, y, x1 - x0, TRACK), QColor(220, 60, 40, alpha))

    # -- mouse --------------------------------------------------------------------------------

    def mousePressEvent(self, event) -> None:
        pick = self._pick(event.position())
        if pick is None:
            return
        if event.button() == Qt.MouseButton.RightButton:
            if len(self.pairs) > 1:
                self.pins_set.emit(self.pairs[: pick[0]] + self.pairs[pick[0] + 1 :])
            return
        self._grab = pick
        self.drag_started.emit()

    def mouseMoveEvent(self, event) -> None:
        if self._grab is None:
            return
        k, track = self._grab
        t = self._t(event.position().x(), track)
        self.pairs = moved_pair(self.pairs, k, track, t, self.n_ref, self.n_other)
        self.update()
        self.pins_dragged.emit(self.pairs)

    def mouseReleaseEvent(self, _event) -> None:
        if self._grab is not None:
            self._grab = None
            self.update()
            self.drag_finished.emit()

    def mouseDoubleClickEvent(self, event) -> None:
        """A new pin where clicked on the reference, at the time the warp maps it to now."""
        a = float(round(self._t(event.position().x(), 0)))
        if not 0 <= a <= self.n_ref - 1 or any(abs(a - p[0]) < 1 for p in self.pairs):
            return
        ref, other = zip(*self.pairs, strict=True) if self.pairs else ((0.0,), (0.0,))
        b = float(round(np.interp(a, ref, other))) if len(ref) > 1 else a
        pairs = sorted([*self.pairs, (a, b)])
        if all(q[1] > p[1] for p, q in pairwise(pairs)):
            self.pins_set.emit(tuple(pairs))


class QtWarpPins(QWidget):
    """The pins editor of the active texture or blend (two clips) operation."""

    def __init__(self, window, edits, parent: QWidget | None = None):
        super().__init__(parent)
        self.window = window
        self.session = window.session
        self.edits = edits
        self.view = PinsView()
        self.heading = QLabel()
        self.suggest_button = QPushButton("Suggest")
        self.suggest_button.setToolTip("Dynamic time warping fills the pins (off the UI thread)")
        self.suggest_button.clicked.connect(self.suggest)
        self.status = QLabel("")
        top = QHBoxLayout()
        top.addWidget(self.heading, 1)
        top.addWidget(self.status)
        top.addWidget(self.suggest_button)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 2, 4, 2)
        layout.addLayout(top)
        layout.addWidget(self.view, 1)
        self.view.drag_started.connect(self.edits.begin)
        self.view.pins_dragged.connect(lambda pairs: self.edits.drag(self._with(pairs)))
        self.view.drag_finished.connect(lambda: self.edits.end("Move a warp pin"))
        self.view.pins_set.connect(lambda pairs: self.edits.set(self._with(pairs), "Warp pins"))
        self.session.operations_changed.connect(AfterResult(self.session, self.refresh, self))
        self.session.frame_changed.connect(self.view.set_frame)
        self._serial = 0
        self.shown = lambda: None  # the window shows the pins' dock

    def _target(self):
        op = self.edits.op
        if isinstance(op, Texture):
            return op, op.texture
        if isinstance(op, Blend) and len(op.clips) == 2:
            return op, op.clips[1]
        return None, None

    def _clip(self, name: str):
        return self.session.clip if name == BASE else stack.sources_of(self.session.state)[name]

    def _with(self, pairs):
        op, _ = self._target()
        return replace(op, warp=tuple(tuple(p) for p in pairs))

    def edit(self) -> None:
        """Show the pins of the active operation, starting from two (its ends) if it has none."""
        op, other = self._target()
        if op is None:
            return
        self.shown()
        if not isinstance(op.warp, tuple):
            n_ref, n_other = self.session.clip.n_frames, self._clip(other).n_frames
            self.edits.set(self._with(((0.0, 0.0), (n_ref - 1.0, n_other - 1.0))), "Warp pins")
        self.refresh()

    def refresh(self) -> None:
        op, other = self._target()
        self.setEnabled(op is not None)
        if op is None or self.session.clip is None:
            self.heading.setText("Pins: select a texture, or a blend of two clips")
            self.view.show_pins((), 1, 1, ("reference", "other"))
            return
        clip = self._clip(other)
        pairs = op.warp if isinstance(op.warp, tuple) else ()
        kind = "pins" if pairs else f"warp {op.warp or 'none'} — choose pins or Suggest"
        self.heading.setText(f"<b>Time warp</b> · {op.op} · {kind}")
        names = ("this clip (reference)", "this clip" if other == BASE else other)
        self.view.show_pins(pairs, self.session.clip.n_frames, clip.n_frames, names)
        if pairs:
            self.shown()  # an operation with pins shows them

    def suggest(self) -> None:
        op, other = self._target()
        if op is None:
            return
        from ..core.edit.warp import suggest_pins

        reference, clip = self.session.clip, self._clip(other)
        self._serial += 1
        serial = self._serial
        self.status.setText("suggesting…")

        def run() -> None:
            try:
                pairs = suggest_pins(reference, clip)
            except ValueError as exc:
                pairs = exc
            self.window.poster.post(lambda: self._on_suggested((serial, pairs)))

        threading.Thread(target=run, name="eqapp-dtw", daemon=True).start()

    def _on_suggested(self, message) -> None:
        serial, pairs = message
        if serial != self._serial:
            return  # a newer suggestion is coming
        self.status.setText("")
        if isinstance(pairs, Exception):
            self.window.show_error("Cannot suggest a warp", str(pairs))
            return
        if self._target()[0] is not None:
            self.edits.set(self._with(pairs), "Suggest warp pins")
