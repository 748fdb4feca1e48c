"""A long status message ends in "…" before the clip's summary on the right, instead of
being cut mid-letter against it."""

from __future__ import annotations

from PySide6.QtGui import QColor


def _ink_columns(image, x0: int, x1: int) -> int:
    """How many pixel columns in [x0, x1) hold text-dark pixels."""
    return sum(
        any(QColor(image.pixel(x, y)).value() < 120 for y in range(image.height()))
        for x in range(x0, x1)
    )


def test_a_long_message_is_elided_before_the_permanent_widgets(window, qtbot):
    bar = window.statusBar()
    units = window.status_units
    assert units.isVisible() and units.text()
    message = "Cannot apply the edit to these clips: " + "/a/long/library/path" * 20
    bar.showMessage(message, 10000)
    qtbot.wait(50)
    shown = bar.shown_message()
    assert bar.currentMessage() == message  # whole for whoever reads it
    assert shown.endswith("…") and message.startswith(shown[:-1])
    assert bar.fontMetrics().horizontalAdvance(shown) <= bar.message_rect().width()
    image = bar.grab().toImage()
    rect = bar.message_rect()
    end = rect.left() + bar.fontMetrics().horizontalAdvance(shown)
    assert _ink_columns(image, 8, 60) > 10  # the message is drawn, and its "…" is its end:
    assert _ink_columns(image, end - 12, end + 1) > 0
    assert _ink_columns(image, end + 2, units.x()) == 0  # nothing up against the summary
    bar.showMessage("Saved", 1000)
    assert bar.shown_message() == "Saved"
