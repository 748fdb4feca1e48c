"""Foot contacts you can edit: one row per foot, the planted intervals as bars (heel in the
upper half, toe in the lower); drag an end, double-click to add an interval, right-click to
delete one. Edits become the recipe's ``rectify.contacts`` (one undo step each). Under each
foot's row a thin one shows the contacts found on the repaired result, heel and toe likewise,
so what the repair made of them reads against what it was asked to hold. Below: the result's
foot metrics. Both are recomputed off the UI thread once the results pause."""

from __future__ import annotations

from dataclasses import replace

from PySide6.QtCore import QPointF, QRectF, Qt, QTimer, Signal
from PySide6.QtGui import QColor, QPainter, QPen, QWheelEvent
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QHBoxLayout,
    QLabel,
    QSizePolicy,
    QVBoxLayout,
    QWidget,
)

from ..core.document import contact_edits
from ..core.document.pipeline import LatestWinsRunner
from .bindings import signals_blocked
from .frame_range import FrameRange
from .settle import AfterResult
from .timeline import CUT_LINE, FOOT_COLOURS
from .undo import LiveDrag, push_state

ROW = 22
RESULT_ROW = 10  # the thin row under each foot: the repaired result's contacts
BLOCK = ROW + RESULT_ROW
MARGIN = 48  # room for the foot's name
GRAB = 6
#: a wheel notch with Shift (or a sideways one) pans by this share of the frames shown
PAN_PER_NOTCH = 0.1
#: the timeline strip's foot colours, so one foot reads the same in both places
#: how long the results must pause before the foot metrics are measured again
MEASURE_AFTER_MS = 120

COLOURS = dict(zip(("left", "right"), FOOT_COLOURS, strict=True))


class ContactRows(QWidget):
    """Emits ``drag_started``, ``contacts_dragged(c)``, ``drag_finished``, ``contacts_set(c)``."""

    drag_started = Signal()
    contacts_dragged = Signal(object)
    drag_finished = Signal()
    contacts_set = Signal(object)

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.contacts = None
        self.result_contacts = None  # found on the repaired result (None: not measured yet)
        self.fps = 30.0
        self.frame = 0
        self.view = FrameRange(0, self.fps)  # the frames shown: the wheel zooms
        self._grab = None  # (foot, interval, side)
        self.setMinimumHeight(2 * BLOCK + 8)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Fixed)
        self.setToolTip(
            "Wheel zooms about the pointer, Shift+wheel pans. Drag an interval's end (its "
            "handles show once zoomed in far enough); double-click adds one; right-click "
            "deletes one"
        )

    def show_contacts(self, contacts, fps: float) -> None:
        # Refreshed with every change of the gains: the same contacts need no repaint.
        if (contacts, fps) != (self.contacts, self.fps):
            n = 0 if contacts is None else contacts.n_frames
            if (n, fps) != (self.view.n_frames, self.view.fps):  # another clip: all of it
                self.view = FrameRange(n, fps)
            self.contacts, self.fps = contacts, fps
            self.update()

    def set_frame(self, frame: int) -> None:
        """The playhead; a zoomed view pages to keep it in sight."""
        self.frame = frame
        self.view = self.view.showing(frame)
        self.update()

    def show_result(self, contacts) -> None:
        """The contacts found on the repaired result (same frames), or None to clear."""
        fits = contacts is not None and self.contacts is not None
        shown = contacts if fits and contacts.n_frames == self.contacts.n_frames else None
        if shown is not self.result_contacts:
            self.result_contacts = shown
            self.update()

    def _feet(self) -> list[str]:
        return [] if self.contacts is None else list(self.contacts.feet)

    def _bar_width(self) -> float:
        return max(self.width() - MARGIN - 6, 1)

    def _bars(self) -> QRectF:
        """Where the bars are drawn (a handle's width either side): right of the names."""
        return QRectF(MARGIN - 1, 0, self._bar_width() + 2, self.height())

    def _x(self, frame: float) -> float:
        return MARGIN + self._bar_width() * self.view.fraction(frame)

    def _frame(self, x: float) -> int:
        f = round(self.view.frame_at((x - MARGIN) / self._bar_width()))
        return int(min(max(f, 0), max(self.contacts.n_frames - 1, 0)))

    def _shown(self, intervals):
        """The intervals at least partly in view."""
        v = self.view
        return [(s, e) for s, e in intervals if e >= v.first and s <= v.end]

    def _grabbable(self, interval) -> bool:
        """An interval's ends have handles (and can be dragged) when they stand apart: zoomed
        out over a long clip they would cover every bar."""
        s, e = interval
        return self._x(e) - self._x(s) >= 2 * GRAB

    def _row_of(self, y: float) -> str | None:
        feet = self._feet()
        k, within = divmod(y - 4, BLOCK)
        return feet[int(k)] if 0 <= k < len(feet) and within < ROW else None

    def end_point(self, foot: str, interval, side: str) -> QPointF:
        """Where ``interval``'s start or end sits (for tests and the mouse)."""
        k = self._feet().index(foot)
        frame = interval[0] if side == "start" else interval[1]
        return QPointF(self._x(frame), 4 + k * BLOCK + ROW / 2)

    def paintEvent(self, _event) -> None:
        p = QPainter(self)
        p.fillRect(self.rect(), QColor(248, 248, 248))
        if self.contacts is None:
            p.drawText(self.rect(), int(Qt.AlignmentFlag.AlignCenter), "no feet recognised")
            return
        for k, foot in enumerate(self._feet()):
            y = 4 + k * BLOCK
            colour = COLOURS.get(foot, QColor(90, 90, 90))
            p.setPen(QColor(60, 60, 60))
            p.drawText(QRectF(2, y, MARGIN - 4, ROW), int(Qt.AlignmentFlag.AlignVCenter), foot)
            self._paint_parts(p, self.contacts, foot, y + 3, ROW - 6, colour)
            p.setClipRect(self._bars())
            for interval in self._shown(self.contacts.intervals(foot)):
                if self._grabbable(interval):
                    for x in map(self._x, interval):  # the ends one drags
                        p.fillRect(QRectF(x - 1, y + 1, 3, ROW - 2), QColor(30, 30, 30))
            p.setClipping(False)
            if self.result_contacts is not None and foot in self.result_contacts.feet:
                p.setPen(QColor(110, 110, 110))
                label = QRectF(2, y + ROW - 2, MARGIN - 4, RESULT_ROW)
                p.drawText(label, int(Qt.AlignmentFlag.AlignVCenter), "result")
                self._paint_parts(p, self.result_contacts, foot, y + ROW, RESULT_ROW - 3,
                                  colour.lighter(135))  # fmt: skip
        self._paint_cuts(p)
        x = self._x(self.frame)
        p.setPen(QColor(200, 30, 30))
        p.drawLine(QPointF(x, 0), QPointF(x, self.height()))
        p.end()

    def _paint_cuts(self, p: QPainter) -> None:
        """Where the body jumps (takes one after another), dashed, as under the timeline: no
        stance runs over one, which a row alone did not say."""
        pen = QPen(CUT_LINE, 1, Qt.PenStyle.DashLine)
        p.setPen(pen)
        p.setClipRect(self._bars())
        for cut in self.contacts.cuts:
            if self.view.first <= cut <= self.view.end:
                x = self._x(cut - 0.5)
                p.drawLine(QPointF(x, 0), QPointF(x, self.height()))
        p.setClipping(False)

    def _paint_parts(self, p: QPainter, contacts, foot: str, y: float, h: float, colour) -> None:
        """``foot``'s heel intervals in the upper half of the band at ``y``, toe in the lower."""
        p.fillRect(QRectF(MARGIN, y, self._bar_width(), h), QColor(225, 225, 225))
        p.setClipRect(self._bars())  # an interval partly in view stops at the bar's ends
        for row, part in enumerate(("heel", "toe")):
            shade = colour if part == "heel" else colour.darker(125)
            for s, e in self._shown(contacts.intervals(foot, part)):
                x0, x1 = self._x(s), self._x(e)
                p.fillRect(QRectF(x0, y + row * h / 2, max(x1 - x0, 2), h / 2), shade)
        p.setClipping(False)

    def _pick(self, pos: QPointF):
        foot = self._row_of(pos.y())
        if foot is None or self.contacts is None:
            return None
        ends = [
            (abs(self.end_point(foot, interval, side).x() - pos.x()), interval, side)
            for interval in self._shown(self.contacts.intervals(foot))
            if self._grabbable(interval)
            for side in ("start", "end")
        ]
        distance, interval, side = min(ends, default=(GRAB + 1, None, None))
        return (foot, interval, side) if distance <= GRAB else None

    def wheelEvent(self, event: QWheelEvent) -> None:
        if self.contacts is None:
            return
        delta = event.angleDelta()
        sideways = delta.x() or (
            delta.y() if event.modifiers() & Qt.KeyboardModifier.ShiftModifier else 0
        )
        if sideways:
            self.view = self.view.panned(-sideways / 120 * PAN_PER_NOTCH * self.view.span)
        else:
            about = self.view.frame_at((event.position().x() - MARGIN) / self._bar_width())
            self.view = self.view.zoomed(about, delta.y() / 120)
        self.update()
        event.accept()

    def mousePressEvent(self, event) -> None:
        if self.contacts is None:
            return
        pos = event.position()
        foot = self._row_of(pos.y())
        if event.button() == Qt.MouseButton.RightButton and foot is not None:
            frame = self._frame(pos.x())
            if contact_edits.interval_at(self.contacts, foot, frame) is not None:
                self.contacts_set.emit(contact_edits.deleted(self.contacts, foot, frame))
            return
        self._grab = self._pick(pos)
        if self._grab is not None:
            self.drag_started.emit()

    def mouseMoveEvent(self, event) -> None:
        if self._grab is None:
            return
        foot, interval, side = self._grab
        frame = self._frame(event.position().x())
        contacts, interval = contact_edits.moved_end(self.contacts, foot, interval, side, frame)
        self._grab = (foot, interval, side)
        self.contacts = contacts
        self.update()
        self.contacts_dragged.emit(contacts)

    def mouseReleaseEvent(self, _event) -> None:
        if self._grab is not None:
            self._grab = None
            self.drag_finished.emit()

    def mouseDoubleClickEvent(self, event) -> None:
        foot = self._row_of(event.position().y())
        if foot is not None and self.contacts is not None:
            frame = self._frame(event.position().x())
            self.contacts_set.emit(contact_edits.added(self.contacts, foot, frame, self.fps))


class QtContactEditor(QWidget):
    def __init__(self, window, parent: QWidget | None = None):
        super().__init__(parent)
        self.window = window
        self.session = window.session
        self.rows = ContactRows()
        self.metrics = QLabel("")
        self.metrics.setToolTip(
            "Foot metrics of the result: slide of planted feet, deepest penetration, float "
            "above the ground during contact, and the pelvis height's mean change"
        )
        self.values: dict | None = None
        self.show_dock = lambda _on: None  # the window shows and hides the dock
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 2, 4, 2)
        layout.addWidget(self.rows)
        bottom = QHBoxLayout()
        bottom.addWidget(self.metrics, 1)
        self.mode = QComboBox()
        self.mode.addItems(["fast", "optimize"])
        self.mode.setToolTip(
            "fast: IK per frame with smoothed corrections (live while dragging); optimize: a "
            "spacetime least-squares polish of it (slower, less crouching, a little more jitter)"
        )
        self.limits = QCheckBox("Joint limits")
        self.limits.setToolTip(
            "Keep each knee and elbow within the original clip's own flexion range (2° "
            "margin), never bending backwards; off, the repair may straighten or overbend the "
            "knees and leaves the elbows as edited"
        )
        bottom.addWidget(QLabel("Repair"))
        bottom.addWidget(self.mode)
        bottom.addWidget(self.limits)
        layout.addLayout(bottom)
        self.mode.currentTextChanged.connect(lambda m: self._set_repair(mode=m))
        self.limits.toggled.connect(lambda on: self._set_repair(limits=on))
        self._drag = LiveDrag(self.session, window.undo)
        self.rows.drag_started.connect(self._drag.begin)
        self.rows.contacts_dragged.connect(self._live)
        self.rows.drag_finished.connect(lambda: self._drag.end("Move a contact"))
        self.rows.contacts_set.connect(self._set)
        # Back to this thread through the window's poster, not a queued signal (see bridge).
        self.runner = LatestWinsRunner(
            lambda outcome: window.poster.post(lambda: self._show_metrics(outcome))
        )
        s = self.session
        s.decomposition_changed.connect(self.refresh)
        s.gains_changed.connect(AfterResult(s, self.refresh, self))
        # Measuring re-runs forward kinematics at 30 fps on a worker: while a slider drags it
        # competed with the edit itself for the two cores on every step, and ran even with the
        # feet not being repaired. Now only while repairing, once the results pause.
        self._measure_later = QTimer(self, singleShot=True, interval=MEASURE_AFTER_MS)
        self._measure_later.timeout.connect(self._measure)
        s.output_changed.connect(self._on_output)
        s.frame_changed.connect(self._on_frame)

    def refresh(self) -> None:
        clip = self.session.clip
        self.rows.show_contacts(self.session.contacts, clip.fps if clip is not None else 30.0)
        if not self.session.state.rectify:
            self._show_result(None)
        repair = self.session.state.repair
        with signals_blocked(self.mode, self.limits):
            self.mode.setCurrentText(repair.mode)
            self.limits.setChecked(repair.limits)
        self.follow_rectify(self.session.state.rectify)

    def _set_repair(self, **change) -> None:
        """A repair option changed: one undo step (the recipe's rectify.mode / limits)."""
        repair = replace(self.session.state.repair, **change)
        if repair != self.session.state.repair:
            after = self.session.with_flags(repair=repair)
            push_state(self.window.undo, self.session, after, "Repair options")

    def follow_rectify(self, on: bool) -> None:
        """The editor shows while the feet are repaired (its contacts are what holds them)."""
        self.show_dock(on)

    def _on_frame(self, frame: int) -> None:
        self.rows.set_frame(frame)

    def _live(self, contacts) -> None:
        self.session.set_state(self.session.with_flags(contacts=contacts))

    def _set(self, contacts) -> None:
        after = self.session.with_flags(contacts=contacts)
        push_state(self.window.undo, self.session, after, "Edit contacts")

    def _on_output(self) -> None:
        if self.session.state.rectify:
            self._measure_later.start()

    def _measure(self) -> None:
        s = self.session
        output, clip, contacts = s.output, s.clip, s.contacts
        if output is None and s.result is not None:
            return  # a long result let go while the next computes: its metrics stay shown
        if output is None or contacts is None or output.n_frames != clip.n_frames:
            self.metrics.setText("")
            return
        units = s.units

        def measure():
            metrics = contact_edits.live_metrics(output, clip, contacts)
            return metrics, contact_edits.detected(output, units)

        self.runner.submit("metrics", measure)

    def _show_result(self, found) -> None:
        """The result's contacts in the editor's thin rows and under the timeline's strip."""
        self.rows.show_result(found)
        timeline = getattr(self.window, "timeline", None)
        if timeline is not None:
            timeline.contacts.show_result(found)

    def _show_metrics(self, outcome) -> None:
        if not self.runner.is_latest(outcome.job):
            return
        if outcome.error is not None:
            self.metrics.setText(f"metrics: {outcome.error}")
            return
        v, found = outcome.value
        self.values = v
        self._show_result(found)
        self.metrics.setText(
            f"slide {v['slide']:.2f} cm/frame · penetration {v['penetration']:.1f} mm · "
            f"float {v['float']:.1f} mm · pelvis drop {v['pelvis_drop']:.1f} cm"
        )


def install(window) -> QtContactEditor:
    editor = QtContactEditor(window)
    dock = window._dock("Contacts", editor, Qt.DockWidgetArea.BottomDockWidgetArea)
    window.contact_editor = editor
    window.contacts_dock = dock
    dock.hide()

    def show_dock(on: bool) -> None:
        # isHidden, not isVisible: before the window is shown every dock is invisible.
        if dock.isHidden() != on:
            return
        dock.setVisible(on)
        if on:  # at its least height: the room it takes comes out of the sliders above
            least = dock.minimumSizeHint().height()
            window.resizeDocks([dock], [least], Qt.Orientation.Vertical)

    editor.show_dock = show_dock
    return editor
