"""The contact editor on a long clip: zoomed out, a contact's two ends share a pixel, so the
handles give way to the bars; the wheel zooms about the pointer until they can be grabbed,
and the view pages to keep the playhead in sight."""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import QPoint, QPointF, Qt
from PySide6.QtGui import QColor, QWheelEvent

from eqapp.core.feet.contacts import Contacts
from eqapp.qt.contact_editor import GRAB, MARGIN, ContactRows
from eqapp.qt.frame_range import MIN_SECONDS, FrameRange


def test_zoom_keeps_the_frame_under_the_pointer_and_stays_in_the_clip():
    r = FrameRange(1001, 100.0)
    assert r.whole and r.span == 1000
    z = r.zoomed(250.0, 1)
    assert z.span == pytest.approx(800) and z.fraction(250.0) == pytest.approx(0.25)
    assert not z.whole
    assert r.zoomed(250.0, 100).span == pytest.approx(MIN_SECONDS * 100.0)
    assert z.zoomed(250.0, -50).whole and z.zoomed(250.0, -50).last is None
    edge = r.zoomed(990.0, 10)  # about a point near the end: the span stays in the clip
    assert edge.end <= 1000 and edge.fraction(990.0) == pytest.approx(0.99)
    assert z.panned(10_000).end == 1000 and z.panned(-10_000).first == 0


def test_the_view_pages_to_the_playhead():
    z = FrameRange(10_000, 30.0).zoomed(0.0, 10)  # frames 0 .. ~1073
    assert z.showing(500) is z
    ahead = z.showing(5000)
    assert ahead.first == 5000 and ahead.span == pytest.approx(z.span)
    back = ahead.showing(10)
    assert back.first <= 10 <= back.end and back.span == pytest.approx(z.span)


def _long_contacts(n=100_000, period=60, planted=36):
    frames = np.arange(n)
    left = (frames % period) < planted
    right = ((frames + period // 2) % period) < planted
    masks = {(f, p): m for f, m in (("left", left), ("right", right)) for p in ("heel", "toe")}
    return Contacts(masks)


def _wheel(rows, x, notches, shift=False):
    pos = QPointF(x, 10)
    mods = Qt.KeyboardModifier.ShiftModifier if shift else Qt.KeyboardModifier.NoModifier
    event = QWheelEvent(
        pos, rows.mapToGlobal(pos), QPoint(), QPoint(0, 120 * notches),
        Qt.MouseButton.NoButton, mods, Qt.ScrollPhase.NoScrollPhase, False,
    )  # fmt: skip
    rows.wheelEvent(event)


def _dark_share(rows) -> float:
    """The share of the left foot's bar painted in the handles' near-black."""
    image = rows.grab().toImage()
    y = 4 + 11  # the middle of the left foot's row
    xs = range(MARGIN + 2, rows.width() - 8)
    dark = sum(QColor(image.pixel(x, y)).value() < 50 for x in xs)
    return dark / len(xs)


def test_a_long_clips_contacts_read_zoomed_out_and_grab_zoomed_in(qtbot):
    rows = ContactRows()
    qtbot.addWidget(rows)
    rows.resize(1100, rows.minimumHeight())
    rows.show()
    contacts = _long_contacts()
    rows.show_contacts(contacts, 120.0)
    first = contacts.intervals("left")[1000]
    end = rows.end_point("left", first, "end")
    # Zoomed out, 100,000 frames in ~1,050 px: the handles would cover the whole bar.
    assert _dark_share(rows) < 0.05
    with qtbot.assertNotEmitted(rows.drag_started):
        qtbot.mousePress(rows, Qt.MouseButton.LeftButton, pos=end.toPoint())
    qtbot.mouseRelease(rows, Qt.MouseButton.LeftButton, pos=end.toPoint())
    # Zoom in about that end until its handles show: it stays under the pointer.
    for _ in range(40):
        _wheel(rows, end.x(), 1)
        if rows._grabbable(first):
            break
    assert rows._grabbable(first) and not rows.view.whole
    assert rows.end_point("left", first, "end").x() == pytest.approx(end.x(), abs=1.0)
    assert 0.0 < _dark_share(rows) < 0.5
    at = rows.end_point("left", first, "end").toPoint()
    with qtbot.waitSignal(rows.contacts_dragged) as dragged:
        qtbot.mousePress(rows, Qt.MouseButton.LeftButton, pos=at)
        qtbot.mouseMove(rows, at + QPoint(-2 * GRAB, 0))
    qtbot.mouseRelease(rows, Qt.MouseButton.LeftButton, pos=at + QPoint(-2 * GRAB, 0))
    moved = dragged.args[0].intervals("left")[1000]
    assert moved[0] == first[0] and moved[1] < first[1]
    # Shift+wheel pans by a tenth of the span; the playhead pages the view.
    before = rows.view
    _wheel(rows, end.x(), -1, shift=True)
    assert rows.view.first == pytest.approx(before.first + 0.1 * before.span)
    rows.set_frame(90_000)
    assert rows.view.first <= 90_000 <= rows.view.end
    assert rows.view.span == pytest.approx(before.span)
    # another clip shows whole
    rows.show_contacts(_long_contacts(5000), 30.0)
    assert rows.view.whole and rows.view.n_frames == 5000


def test_the_rows_mark_where_the_body_jumps_in_view_only(qtbot):
    """Takes one after another: a dashed line between the frames either side of each cut
    (no stance runs over one), as the timeline's strip draws it; zoomed away, none."""
    from eqapp.qt.timeline import CUT_LINE

    rows = ContactRows()
    qtbot.addWidget(rows)
    rows.resize(800, rows.minimumHeight())
    rows.show()
    frames = np.arange(300)
    planted = (frames % 60) < 30
    masks = {(f, p): planted for f in ("left", "right") for p in ("heel", "toe")}
    rows.show_contacts(Contacts(masks, cuts=(100, 200)), 30.0)

    def red_in_column(x: int) -> int:  # the line's pixel column may round either way
        image = rows.grab().toImage()
        return max(
            sum(QColor(image.pixel(c, y)) == CUT_LINE for y in range(rows.height()))
            for c in (x - 1, x, x + 1)
        )

    columns = [int(rows._x(cut - 0.5)) for cut in (100, 200)]
    assert all(red_in_column(x) > rows.height() // 4 for x in columns)
    assert red_in_column(round(rows._x(150))) == 0
    for _ in range(12):  # zoomed in about frame 20: both cuts out of view
        _wheel(rows, rows._x(20), 1)
    assert rows.view.end < 100
    assert red_in_column(columns[0]) == 0
