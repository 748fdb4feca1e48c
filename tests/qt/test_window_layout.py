"""The window at a small laptop's size (1024x700): everything inside it, nothing squashed."""

from __future__ import annotations

from pathlib import Path

import pytest
from PySide6.QtCore import QPoint, QRect
from PySide6.QtWidgets import QAbstractScrollArea, QWidget

from eqapp.core.document.operations import Texture
from tests.qt.conftest import save_shot, wait_output

SMALL = (1024, 700)
DATA = Path(__file__).parents[1] / "data"


def _inside_scroll_area(widget: QWidget) -> bool:
    parent = widget.parentWidget()
    while parent is not None:
        if isinstance(parent, QAbstractScrollArea):
            return True
        parent = parent.parentWidget()
    return False


def _outside(window) -> list[str]:
    """Visible widgets (not scrolled content) that stick out of the window."""
    bounds = window.rect()
    out = []
    for widget in window.findChildren(QWidget):
        if not widget.isVisible() or widget.isWindow() or _inside_scroll_area(widget):
            continue
        rect = QRect(widget.mapTo(window, QPoint(0, 0)), widget.size())
        if not bounds.contains(rect):
            out.append(f"{type(widget).__name__} {widget.objectName()!r} at {rect}")
    return out


@pytest.fixture
def small_window(window, qtbot):
    window.resize(*SMALL)
    qtbot.waitUntil(lambda: (window.width(), window.height()) == SMALL, timeout=5000)
    qtbot.wait(100)  # let the docks and splitters settle
    return window


def test_the_window_can_be_1024x700(window):
    hint = window.minimumSizeHint()
    assert hint.width() <= SMALL[0] and hint.height() <= SMALL[1], hint


@pytest.mark.parametrize("bands", [False, True])
def test_every_widget_is_inside_the_window_at_1024x700(small_window, qtbot, bands):
    small_window.plots.show_bands.setChecked(bands)
    small_window.session.set_selection(["Hips"])  # positions and rotations: two plots
    qtbot.wait(100)
    assert (small_window.width(), small_window.height()) == SMALL
    assert _outside(small_window) == []
    save_shot(small_window, f"layout_1024x700{'_bands' if bands else ''}")


def test_equalizer_controls_are_whole_at_1024x700(small_window):
    bounds = small_window.rect()
    panel = small_window.equalizer
    assert len(panel.sliders) >= 5
    parts = [panel.reset] + [
        w for s in panel.sliders.values() for w in (s.field, s.solo, s.mute, s.hz, s.slider)
    ]
    for part in parts:
        rect = QRect(part.mapTo(small_window, QPoint(0, 0)), part.size())
        assert bounds.contains(rect), (part, rect)
        assert part.visibleRegion().boundingRect().size() == part.size(), part


def test_scrub_slider_keeps_its_length_at_1024x700(small_window):
    timeline = small_window.timeline
    assert timeline.slider.width() >= 200
    label = QRect(timeline.time_label.mapTo(small_window, QPoint(0, 0)), timeline.time_label.size())
    loop = QRect(timeline.loop.mapTo(small_window, QPoint(0, 0)), timeline.loop.size())
    assert not label.intersects(loop)


def test_docks_keep_their_width_from_clip_to_clip(small_window, qtbot):
    from tests.qt.conftest import wait_output as wait

    dock = small_window.findChild(QWidget, "dock_equalizer")
    width = dock.width()
    before = small_window.session.output
    small_window.open_path(_other_clip())
    wait(qtbot, small_window, previous=before)
    qtbot.wait(100)
    assert dock.width() == width
    # Perception Neuron's deep finger joints: the tree scrolls sideways, names are whole.
    tree = small_window.joint_tree.tree
    assert tree.horizontalScrollBar().maximum() > 0
    assert tree.columnWidth(0) > tree.viewport().width()
    # and a name cut at the panel's edge says itself, with its chain, under the pointer
    thumb = small_window.joint_tree.items["RightHandThumb3"]
    tip = thumb.toolTip(0).splitlines()
    assert tip[0] == "RightHandThumb3"
    assert tip[1].startswith("Hips › ") and tip[1].endswith(" › RightHandThumb2 › RightHandThumb3")


def _other_clip():
    from pathlib import Path

    return Path(__file__).parents[1] / "data" / "perception_neuron_milad_idle.bvh"


def test_bands_show_while_the_clip_decomposes(window, qtbot):
    """Placeholder sliders, disabled, while computing: the dock does not empty and refill."""
    before = window.session.output
    window.open_path(_other_clip())
    assert window.session.equalizer is None  # decomposing: its result is posted later
    sliders = window.equalizer.sliders
    assert len(sliders) >= 4 and not any(s.isEnabled() for s in sliders.values())
    wait_output(qtbot, window, previous=before)
    assert all(s.isEnabled() for s in window.equalizer.sliders.values())


@pytest.fixture
def background_window(qtbot, settings):
    """The window as the app opens it: shown at once, the clip read off the UI thread."""
    import shiboken6
    from PySide6.QtWidgets import QMessageBox

    from eqapp.app import build_window

    win = build_window(play=False, settings=settings, background=True)
    win.ask_save = lambda doing: QMessageBox.StandardButton.Discard
    win.confirm = lambda *args: False
    win.show()
    qtbot.waitExposed(win)
    wait_output(qtbot, win)
    yield win
    win.session.mark_saved()
    win.close()
    win.session.runner.shutdown()
    shiboken6.delete(win)


def test_the_curves_keep_their_share_when_the_clip_loads_after_the_window_shows(
    background_window, qtbot
):
    window = background_window
    window.resize(*SMALL)
    qtbot.waitUntil(lambda: (window.width(), window.height()) == SMALL, timeout=5000)
    qtbot.wait(100)
    stage, curves = window.centralWidget().sizes()
    assert curves >= 0.3 * (stage + curves), (stage, curves)  # it was 100 px of 600


def test_a_texture_panel_gets_the_right_columns_room_at_1024x700(small_window, qtbot, tmp_path):
    import json

    data = Path(__file__).parents[1] / "data"
    recipe = {
        "eqapp_recipe": 1,
        "sources": {"walk": {"path": str(data / "cmu_02_01_walk.bvh")},
                    "jog": {"path": str(data / "cmu_unidentified_jog.bvh")}},
        "base": "walk",
        "operations": [{"op": "equalize", "gains": {}},
                       {"op": "texture", "texture": "jog", "joints": ["LeftUpLeg"],
                        "weights": {"D1": 1.0}}],
    }  # fmt: skip
    path = tmp_path / "texture.json"
    path.write_text(json.dumps(recipe))
    before = small_window.session.output
    assert small_window.open_recipe(path)
    wait_output(qtbot, small_window, previous=before)
    ops = small_window.operations
    dock = ops.parentWidget()
    ops.list.setCurrentRow(0)
    qtbot.wait(100)
    sliders = small_window.equalizer.sliders["A"].slider.height()
    equalize_room = dock.height()
    ops.list.setCurrentRow(1)  # the texture: its panel needs the room now
    panel = ops.panels[Texture]
    qtbot.waitUntil(lambda: panel.isVisible(), timeout=3000)
    qtbot.wait(100)
    assert dock.height() > equalize_room + 50
    assert panel.visibleRegion().boundingRect().height() >= 130  # it had a 70-px window
    for slider in panel.sliders.values():  # every weight on screen without scrolling
        assert slider.visibleRegion().boundingRect() == slider.rect(), slider.label.text()
    ops.list.setCurrentRow(0)  # back to the equalize: the sliders get their length back
    qtbot.wait(100)
    assert small_window.equalizer.sliders["A"].slider.height() == sliders
    assert ops.list.height() < 80  # two rows, not the room of the panel below


def test_a_blend_panel_takes_what_it_needs_and_the_sliders_keep_the_rest(small_window, qtbot, clip):
    """A blend's rows need ~200 px: the panel gets them, and the equalizer's sliders stay on
    screen (a fixed 3/4 of the column left 200 px blank under the rows and scrolled the
    sliders away); a clip added is a column beside, and a new row of bands would refit."""
    from eqapp.core.document.operations import Blend

    window = small_window
    ops = window.operations
    action = next(a for a in ops.add_button.menu().actions() if a.text() == "Blend")
    before = window.session.output
    action.trigger()
    wait_output(qtbot, window, previous=before)
    panel = ops.panels[Blend]
    qtbot.waitUntil(lambda: panel.isVisible() and bool(panel.sliders), timeout=5000)
    qtbot.wait(100)

    def on_screen(widget) -> bool:
        return widget.visibleRegion().boundingRect() == widget.rect()

    assert all(on_screen(s) for s in panel.sliders.values())
    slider = window.equalizer.sliders["A"].slider
    assert on_screen(slider) and slider.height() >= 100, slider.height()
    blank = ops.scroll.viewport().height() - panel.sizeHint().height()
    assert 0 <= blank < 30, blank  # the dock is as high as what it shows
    before = window.session.output
    panel.add_clip(clip("cmu_unidentified_jog"))
    qtbot.waitUntil(lambda: len(window.session.state.sources) == 1, timeout=20000)
    wait_output(qtbot, window, previous=before)
    qtbot.wait(100)
    assert all(on_screen(s) for s in panel.sliders.values())
    assert on_screen(slider)


def test_the_contact_strip_keeps_the_window_on_a_small_screen(small_window, qtbot):
    """With Repair Feet on, the contact strip's dock joins the bottom: the docks above
    give it room (the equalizer scrolls) instead of the window growing past the screen."""
    from eqapp.qt.placement import fitted

    small_window.rectify_action.setChecked(True)
    dock = small_window.contacts_dock
    qtbot.waitUntil(dock.isVisible, timeout=5000)
    qtbot.wait(200)
    assert (small_window.width(), small_window.height()) == SMALL
    assert _outside(small_window) == []
    assert small_window.rect().contains(QRect(dock.mapTo(small_window, QPoint(0, 0)), dock.size()))
    opened = fitted(QRect(0, 0, *SMALL)).height()  # the window as it opens on such a screen
    assert small_window.minimumSizeHint().height() <= opened
    scroller = small_window.equalizer_dock.widget()
    panel = scroller.widget()
    assert panel.height() >= panel.minimumSizeHint().height()  # whole, scrolled to
    sliders = small_window.equalizer.sliders.values()
    assert all(s.slider.height() >= s.slider.minimumHeight() >= 100 for s in sliders)


def test_the_equalizer_does_not_scroll_beside_the_contact_strip_on_a_1280x800_screen(window, qtbot):
    """The window as it opens on a common laptop screen, Repair Feet on: the sliders give
    up some throw, the S/M buttons stay in view (they scrolled 15 px out of it)."""
    from eqapp.qt.placement import fitted

    size = fitted(QRect(0, 0, 1280, 800)).size()
    window.resize(size)
    window.rectify_action.setChecked(True)
    qtbot.waitUntil(window.contacts_dock.isVisible, timeout=5000)
    qtbot.wait(200)
    assert window.size() == size
    scroller = window.equalizer_dock.widget()
    assert scroller.verticalScrollBar().maximum() == 0
    for slider in window.equalizer.sliders.values():
        assert slider.slider.height() >= 100
        assert slider.mute.visibleRegion().boundingRect().size() == slider.mute.size()


def test_the_room_a_hidden_contact_strip_leaves_goes_back_to_the_view(window, qtbot):
    """Repair Feet off (or a new clip, where it starts off) hides the contact strip: its
    room went to the timeline, an empty band 126 px tall between the view and the scrub bar."""
    timeline = window.timeline.parentWidget()
    view_height, timeline_height = window.centralWidget().height(), timeline.height()
    window.rectify_action.setChecked(True)
    qtbot.waitUntil(window.contacts_dock.isVisible, timeout=5000)
    qtbot.waitUntil(lambda: window.centralWidget().height() < view_height, timeout=5000)
    window.rectify_action.setChecked(False)
    qtbot.waitUntil(lambda: not window.contacts_dock.isVisible(), timeout=5000)
    qtbot.wait(200)
    assert timeline.height() == timeline_height
    assert window.centralWidget().height() == view_height


@pytest.mark.parametrize(
    ("hz", "text"),
    [
        ((3.75, 7.5), "3.75–7.5"),  # 120 fps: three figures fit
        ((0.0, 3.90625), "0–3.91"),
        ((3.90625, 7.8125), "3.9–7.8"),  # 125 fps: 3.91–7.81 was cut at both edges
        ((15.625, 31.25), "16–31"),
    ],
)
def test_a_bands_frequencies_fit_its_column(qtbot, hz, text):
    from eqapp.qt.band_slider import BAND_WIDTH, BandSlider

    slider = BandSlider("D2", hz)
    qtbot.addWidget(slider)
    assert slider.hz.text() == f"{text}\nHz"
    metrics = slider.hz.fontMetrics()
    assert metrics.horizontalAdvance(text) <= BAND_WIDTH - 4
    assert f"{hz[0]:.3g}–{hz[1]:.3g} Hz" in slider.hz.toolTip()


def test_the_bands_of_a_clip_show_their_frequencies_alike(window, qtbot, tmp_path):
    """At 125 fps (Perception Neuron) one band's figures do not fit: none shows three."""
    clip = DATA / "perception_neuron_milad_idle.bvh"
    assert window.open_path(clip)
    wait_output(qtbot, window)
    texts = [s.hz.text().splitlines()[0] for s in window.equalizer.sliders.values()]
    assert texts[:2] == ["0–3.9", "3.9–7.8"] and texts[-1] == "31–62"
