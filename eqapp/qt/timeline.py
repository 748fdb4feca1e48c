"""Playback and scrubbing. Playback follows the wall clock at the clip's frame rate and
drops frames rather than slowing down when drawing cannot keep up."""

from __future__ import annotations

import time

from PySide6.QtCore import QRectF, Qt, QTimer, Signal
from PySide6.QtGui import QColor, QPainter, QPixmap
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QGridLayout,
    QLabel,
    QSlider,
    QSpinBox,
    QStyle,
    QStyleOptionSlider,
    QToolButton,
    QWidget,
)

from ..core.document.session import Session
from .bindings import signals_blocked

SPEEDS = (0.25, 0.5, 1.0, 1.5, 2.0)
#: Left and right feet in the contact strip: green and purple, not the 3D view's blue ghost
#: and orange edit, so a strip colour never reads as "original" or "edit".
FOOT_COLOURS = (QColor(40, 170, 110), QColor(150, 90, 200))


class Playback:
    """The clock: which frame should show now, given when play started and the speed."""

    def __init__(self, fps: float = 120.0):
        self.fps = fps
        self.speed = 1.0
        self.loop = True
        self.region: tuple[int, int] | None = None  # (first, last) frame of the loop region
        self._start_time = 0.0
        self._start_frame = 0

    def start(self, frame: int, now: float | None = None) -> None:
        self._start_time = time.perf_counter() if now is None else now
        self._start_frame = frame

    def bounds(self, n_frames: int) -> tuple[int, int]:
        """(first, last) frame playback stays in: the loop region, or the whole clip."""
        if self.region is None:
            return 0, n_frames - 1
        first, last = self.region
        return max(0, min(first, n_frames - 1)), max(0, min(last, n_frames - 1))

    def frame_at(self, now: float, n_frames: int) -> tuple[int, bool]:
        """(frame, still playing) at wall-clock time ``now``."""
        first, last = self.bounds(n_frames)
        frame = self._start_frame + int((now - self._start_time) * self.fps * self.speed)
        if frame <= last:
            return frame, True
        if self.loop:
            return first + (frame - first) % (last - first + 1), True
        return last, False


class ContactStrip(QWidget):
    """One row per foot; filled where the foot is held planted (the contacts detected on the
    original, or as edited in the contact editor), and — as the contact editor shows them —
    a thin dark line at the row's foot where the repaired result plants it. It sits under the
    scrub bar, and a frame is drawn where the bar's handle is centred at that frame."""

    def __init__(self, session: Session, parent: QWidget | None = None):
        super().__init__(parent)
        self.session = session
        self.region: tuple[int, int] | None = None
        self.result_contacts = None  # found on the repaired result (None: not measured)
        self._cached = None  # (size, region, ratio, result), contacts, clip, the pixmap
        self._playhead = 0  # the frame whose playhead line was painted last
        self.insets = (0.0, 0.0)  # px from each side to where the scrub bar's handle centre stops
        self.setMinimumHeight(20)
        self.setMaximumHeight(26)
        self.setToolTip(
            "Foot contacts held (detected on the original clip, or as edited): left foot "
            "green (top row), right foot purple (bottom row); the thin dark line under a row: "
            "where the repaired result plants that foot"
        )

    def show_result(self, contacts) -> None:
        """The contacts found on the repaired result (same frames as the clip), or None."""
        clip = self.session.clip
        fits = contacts is not None and clip is not None and contacts.n_frames == clip.n_frames
        self.result_contacts = contacts if fits else None
        self.update()

    def paintEvent(self, _event) -> None:
        painter = QPainter(self)
        painter.drawPixmap(0, 0, self._strip())
        clip = self.session.clip
        if self.session.contacts is not None and clip is not None:
            self._playhead = self.session.frame
            x = self.frame_x(self._playhead)
            painter.setPen(QColor(20, 20, 20))
            painter.drawLine(int(x), 0, int(x), self.height())
        painter.end()

    def move_playhead(self, new: int) -> None:
        """Repaint the two columns the playhead leaves (where it was painted last) and
        enters, not the whole strip."""
        if self.session.clip is None:
            return
        for frame in (self._playhead, new):
            self.update(int(self.frame_x(frame)) - 1, 0, 3, self.height())

    def frame_x(self, frame: float) -> float:
        """The strip's x of ``frame``'s centre: under the scrub bar's handle at that frame."""
        clip = self.session.clip
        last = max(1, clip.n_frames - 1) if clip is not None else 1
        left, right = self.insets
        return left + frame * (self.width() - left - right) / last

    def _strip(self) -> QPixmap:
        """The strip without its playhead, drawn again only when what it shows changes (it
        was redrawn, every interval of both feet, on every frame of playback)."""
        contacts, clip = self.session.contacts, self.session.clip
        shown = (self.region, id(self.result_contacts))
        key = (self.size(), self.insets, self.devicePixelRatio(), shown)
        cached = self._cached
        if cached is not None and cached[0] == key and cached[1] is contacts and cached[2] is clip:
            return cached[3]
        ratio = self.devicePixelRatio()
        pixmap = QPixmap(self.size() * ratio)
        pixmap.setDevicePixelRatio(ratio)
        painter = QPainter(pixmap)
        painter.fillRect(self.rect(), QColor(235, 235, 235))
        if contacts is not None and clip is not None:
            self._paint_contacts(painter, contacts)
        painter.end()
        self._cached = (key, contacts, clip, pixmap)
        return pixmap

    def _paint_contacts(self, painter: QPainter, contacts) -> None:
        feet = list(contacts.feet)
        height = self.height() / max(1, len(feet))
        if self.region is not None:
            painter.fillRect(self._span(*self.region, 0, self.height()), QColor(250, 215, 90))
        for row, foot in enumerate(feet):
            colour = FOOT_COLOURS[row % 2]
            for start, end in contacts.intervals(foot):
                painter.fillRect(self._span(start, end, row * height + 1, height - 2), colour)
            result = self.result_contacts
            if result is None or foot not in result.feet:
                continue
            for start, end in result.intervals(foot):
                painter.fillRect(self._span(start, end, (row + 1) * height - 3, 2), RESULT_LINE)
        painter.setPen(CUT_LINE)  # where the body jumps: takes one after another, a glitch
        for cut in contacts.cuts:
            x = int(self.frame_x(cut - 0.5))
            painter.drawLine(x, 0, x, self.height())

    def _span(self, first: int, last: int, y: float, height: float) -> QRectF:
        """Frames ``first..last`` (each as wide as a frame's step, centred on it), rows
        ``y..y + height``."""
        left, right = self.frame_x(first - 0.5), self.frame_x(last + 0.5)
        return QRectF(left, y, right - left, height)


#: the repaired result's contacts under each foot's row
RESULT_LINE = QColor(40, 40, 40)
#: a cut: the body jumps between the frames either side
CUT_LINE = QColor(200, 40, 40)


class QtTimeline(QWidget):
    playing_changed = Signal(bool)

    def __init__(self, session: Session, parent: QWidget | None = None):
        super().__init__(parent)
        self.session = session
        self.clock = Playback()
        self.timer = QTimer(self)
        self.timer.setTimerType(Qt.TimerType.PreciseTimer)
        self.timer.setInterval(15)
        self.timer.timeout.connect(self._tick)
        self.ticks = 0
        style = self.style()
        self.play = QToolButton()
        self.play.setCheckable(True)
        self.play.setIcon(style.standardIcon(QStyle.StandardPixmap.SP_MediaPlay))
        self.play.setToolTip("Play / pause (Space)")
        self.play.toggled.connect(self.set_playing)
        self.back = QToolButton()
        self.back.setIcon(style.standardIcon(QStyle.StandardPixmap.SP_MediaSeekBackward))
        self.back.setToolTip("Previous frame (←)")
        self.back.clicked.connect(lambda: self.step(-1))
        self.forward = QToolButton()
        self.forward.setIcon(style.standardIcon(QStyle.StandardPixmap.SP_MediaSeekForward))
        self.forward.setToolTip("Next frame (→)")
        self.forward.clicked.connect(lambda: self.step(1))
        self.slider = QSlider(Qt.Orientation.Horizontal)
        self.slider.setToolTip("Scrub")
        self.slider.setMinimumWidth(240)
        self.slider.valueChanged.connect(self._on_scrub)
        self.frame_box = QSpinBox()
        self.frame_box.setToolTip("Current frame")
        self.frame_box.valueChanged.connect(self._on_scrub)
        self.time_label = QLabel("0.00 s")
        self.time_label.setMinimumWidth(
            self.time_label.fontMetrics().horizontalAdvance("0000.00 / 0000.00 s")
        )
        self.loop = QCheckBox("Loop")
        self.loop.setChecked(True)
        self.loop.toggled.connect(lambda on: setattr(self.clock, "loop", on))
        self.speed = QComboBox()
        self.speed.addItems([f"{s:g}×" for s in SPEEDS])
        self.speed.setCurrentIndex(SPEEDS.index(1.0))
        self.speed.setToolTip("Playback speed")
        self.speed.currentIndexChanged.connect(self._on_speed)
        self.contacts = ContactStrip(session)
        self.region_label = QLabel("")
        self.region_label.setToolTip(
            "Loop region: [ and ] set its first and last frame at the playhead, Alt+[ clears"
            " it (Playback menu); File › Export Frame Range saves just these frames"
        )
        layout = QGridLayout(self)
        layout.setContentsMargins(4, 2, 4, 2)
        layout.setVerticalSpacing(1)
        row = (self.back, self.play, self.forward, self.slider, self.frame_box, self.time_label)
        for column, w in enumerate((*row, self.region_label, self.loop, self.speed)):
            layout.addWidget(w, 0, column)
        layout.setColumnStretch(3, 1)
        layout.addWidget(self.contacts, 1, 3)  # under the scrub bar, frame for frame
        session.clip_changed.connect(self._on_clip)
        session.frame_changed.connect(self._show_frame)
        session.decomposition_changed.connect(lambda: self.contacts.update())
        session.output_changed.connect(lambda: self.contacts.update())  # edited contacts

    def resizeEvent(self, event) -> None:
        super().resizeEvent(event)
        self._align_contacts()

    def showEvent(self, event) -> None:
        super().showEvent(event)
        self._align_contacts()

    def _align_contacts(self) -> None:
        """The strip's frames under the scrub bar's handle centre: the handle's centre runs
        from half a handle inside the groove's left end to half a handle inside its right."""
        option = QStyleOptionSlider()
        self.slider.initStyleOption(option)
        style, control = self.slider.style(), QStyle.ComplexControl.CC_Slider
        groove = style.subControlRect(control, option, QStyle.SubControl.SC_SliderGroove)
        handle = style.subControlRect(control, option, QStyle.SubControl.SC_SliderHandle)
        half = handle.width() / 2
        right = self.slider.width() - (groove.x() + groove.width())
        insets = (groove.x() + half, right + half)
        if insets != self.contacts.insets:
            self.contacts.insets = insets
            self.contacts.update()

    # -- loop region -------------------------------------------------------------------------

    @property
    def region(self) -> tuple[int, int] | None:
        return self.clock.region

    def set_region(self, region: tuple[int, int] | None) -> None:
        """Loop (and export) frames ``first..last``; None for the whole clip."""
        if region is not None:
            first, last = sorted(int(v) for v in region)
            region = (first, last)
        self.clock.region = region
        self.contacts.region = region
        self.region_label.setText("" if region is None else f"loop {region[0]}–{region[1]}")
        self.contacts.update()
        if self.playing:
            self.clock.start(self.session.frame)

    def mark_in(self) -> None:
        """The loop region starts at the playhead (and ends where it ended, or at the end)."""
        clip = self.session.clip
        if clip is None:
            return
        last = self.region[1] if self.region else clip.n_frames - 1
        self.set_region((self.session.frame, max(last, self.session.frame)))

    def mark_out(self) -> None:
        clip = self.session.clip
        if clip is None:
            return
        first = self.region[0] if self.region else 0
        self.set_region((min(first, self.session.frame), self.session.frame))

    def clear_region(self) -> None:
        self.set_region(None)

    def _on_clip(self) -> None:
        self.set_region(None)
        clip = self.session.clip
        n = 1 if clip is None else clip.n_frames
        with signals_blocked(self.slider, self.frame_box):
            for w in (self.slider, self.frame_box):
                w.setRange(0, n - 1)
        if clip is not None:
            self.clock.fps = clip.fps
        self._show_frame(self.session.frame)

    def _show_frame(self, frame: int) -> None:
        with signals_blocked(self.slider, self.frame_box):
            for w in (self.slider, self.frame_box):
                w.setValue(frame)
        clip = self.session.clip
        if clip is not None:
            self.time_label.setText(f"{frame * clip.frame_time:6.2f} / {clip.duration:.2f} s")
        self.contacts.move_playhead(frame)

    def _on_scrub(self, frame: int) -> None:
        self.session.set_frame(frame)
        if self.timer.isActive():
            self.clock.start(self.session.frame)

    def _on_speed(self, index: int) -> None:
        self.clock.speed = SPEEDS[index]
        self.clock.start(self.session.frame)

    @property
    def playing(self) -> bool:
        return self.timer.isActive()

    def set_playing(self, on: bool) -> None:
        if on == self.playing:
            return
        if on and self.session.clip is not None:
            frame = self.session.frame
            first, last = self.clock.bounds(self.session.clip.n_frames)
            if not first <= frame < last:
                frame = first
                self.session.set_frame(frame)
            self.clock.start(frame)
            self.timer.start()
        else:
            self.timer.stop()
        with signals_blocked(self.play):
            self.play.setChecked(self.playing)
        icon = (
            QStyle.StandardPixmap.SP_MediaPause
            if self.playing
            else QStyle.StandardPixmap.SP_MediaPlay
        )
        self.play.setIcon(self.style().standardIcon(icon))
        self.playing_changed.emit(self.playing)

    def toggle(self) -> None:
        self.set_playing(not self.playing)

    def go_to(self, frame: int) -> None:
        """Jump to ``frame`` (negative counts from the end), paused."""
        clip = self.session.clip
        if clip is None:
            return
        self.set_playing(False)
        self.session.set_frame(frame % clip.n_frames)

    def step(self, delta: int) -> None:
        self.set_playing(False)
        self.session.set_frame(self.session.frame + delta)

    def _tick(self) -> None:
        clip = self.session.clip
        if clip is None:
            self.set_playing(False)
            return
        frame, still = self.clock.frame_at(time.perf_counter(), clip.n_frames)
        self.ticks += 1
        self.session.set_frame(frame)
        if not still:
            self.set_playing(False)
