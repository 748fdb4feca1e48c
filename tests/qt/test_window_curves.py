"""The curve plots: rotations and positions on their own axes, Euler curves unwrapped,
legends beside the plots rather than over the curves."""

from __future__ import annotations

import numpy as np

from eqapp.render.curves import band_lanes, unwrap_degrees, unwrap_like


def test_unwrap_removes_the_180_jump():
    turning = np.linspace(150.0, 210.0, 61)
    wrapped = (turning + 180.0) % 360.0 - 180.0
    assert np.abs(np.diff(wrapped)).max() > 300
    np.testing.assert_allclose(unwrap_degrees(wrapped[:, None])[:, 0], turning)


def test_output_is_drawn_on_the_inputs_branch():
    reference = np.array([[170.0], [190.0]])
    out = unwrap_like(np.array([[-185.0], [-165.0]]), reference)
    np.testing.assert_allclose(out[:, 0], [175.0, 195.0])


def test_band_lanes_scale_each_band_to_its_lane():
    t = np.linspace(0, 1, 200)
    curves, ticks, peaks = band_lanes({"A": 40 * np.sin(6 * t), "D1": 0.1 * np.sin(90 * t)})
    assert ticks == [(1.0, "A"), (0.0, "D1")]
    assert peaks["A"] > 30 and peaks["D1"] < 0.11
    assert np.ptp(curves["D1"]) > 0.6 and np.abs(curves["D1"]).max() <= 0.5


def test_root_positions_and_rotations_have_separate_labelled_axes(window):
    plots = window.plots
    window.session.set_selection(["Hips"])
    assert plots.position_plot.isVisible() and plots.channel_plot.isVisible()
    left = plots.position_plot.getPlotItem().getAxis("left").labelText
    assert "position" in left and window.session.units.unit in left
    assert "°" in plots.channel_plot.getPlotItem().getAxis("left").labelText
    assert "X&nbsp;pos" in plots.legend.text() and "Z&nbsp;rot" in plots.legend.text()
    assert plots.channel_plot.getPlotItem().legend is None  # nothing drawn over the curves
    window.session.set_selection(["LeftLeg"])
    assert not plots.position_plot.isVisible()


def test_a_wrapping_euler_channel_is_drawn_without_jumps(window):
    hips = window.session.clip.skeleton.index("Hips")
    columns = window.session.clip.skeleton.rotation_columns[hips]
    window.session.set_selection(["Hips"])
    plots = window.plots
    raw = window.session.clip.channels[:, columns]
    for k, curve in enumerate(
        c for c, rot in zip(plots.inputs, plots._rotation_columns, strict=True) if rot
    ):
        drawn = np.asarray(curve.getData()[1])
        assert np.abs(np.diff(drawn)).max() < 180
        np.testing.assert_allclose((drawn - raw[:, k] + 180) % 360 - 180, 0, atol=1e-6)


def test_y_range_is_kept_while_it_holds_the_curves():
    from eqapp.qt.plots import y_range_for

    assert y_range_for((0.0, 10.0), (-2.0, 12.0)) is None  # holds them, not too tall
    grown = y_range_for((0.0, 20.0), (-2.0, 12.0))
    assert grown is not None and grown[0] < 0.0 and grown[1] > 20.0
    shrunk = y_range_for((0.0, 1.0), (-2.0, 12.0))  # far too tall: fitted again
    assert shrunk is not None and shrunk[1] - shrunk[0] < 2.0


def test_plots_fit_input_and_output_and_follow_a_boost(window, qtbot):
    from tests.qt.conftest import wait_output

    session, plots = window.session, window.plots
    session.set_selection(["LeftUpLeg"])
    box = plots.channel_plot.getViewBox()
    low, high = box.viewRange()[1]
    drawn = np.concatenate([np.asarray(c.getData()[1]) for c in plots.inputs])
    assert low <= drawn.min() and drawn.max() <= high
    assert (high - low) < 2.0 * np.ptp(drawn) + 1e-6
    x0, x1 = box.viewRange()[0]
    assert x0 <= 0 and x1 >= session.clip.n_frames - 1
    previous = session.result
    session.set_state(session.with_selected_gain("A", 3.0))
    wait_output(qtbot, window, previous)
    out = plots._display(plots._joint_channels(session.output), plots._unwrapped_input)
    assert out.max() > high or out.min() < low  # the boost leaves the first range
    qtbot.waitUntil(lambda: box.viewRange()[1][1] >= out.max(), timeout=5000)
    assert box.viewRange()[1][0] <= out.min()


def test_the_output_curves_build_only_the_shown_joints_channels(window, qtbot):
    """A new result is plotted from its joint's columns: the whole body's Euler channels are
    not assembled on the UI thread (they are computed on demand), yet drawn as they are."""
    from tests.qt.conftest import wait_output

    session, plots = window.session, window.plots
    session.set_selection(["LeftUpLeg"])
    previous = session.result
    session.set_state(session.with_selected_gain("A", 2.0))
    output = wait_output(qtbot, window, previous)
    sk = session.clip.skeleton
    j = sk.index(plots.joint)
    columns = sk.channel_starts[j] + np.arange(len(sk.channels[j]))

    def drawn() -> np.ndarray:
        return np.stack([np.asarray(c.getData()[1]) for c in plots.outputs], axis=1)

    expected = plots._display(output.joint_channels([j]), plots._unwrapped_input)
    qtbot.waitUntil(lambda: drawn().shape == expected.shape and np.array_equal(drawn(), expected))
    assert output.computed("channels") is None  # neither the plot nor the rest built them
    whole = plots._display(output.channels[:, columns], plots._unwrapped_input)
    assert drawn().tobytes() == whole.tobytes()


def test_curves_shown_later_are_drawn_at_their_plots_width(window, qtbot):
    """A plot made visible (bands, positions) downsamples for its width, not its hidden one."""
    session, plots = window.session, window.plots
    session.set_selection(["LeftLeg"])
    plots.show_bands.setChecked(True)
    session.set_selection(["Hips"])  # the position plot appears
    qtbot.wait(200)
    n = session.clip.n_frames
    for plot, curves in ((plots.band_plot, plots.band_curves), (plots.position_plot, None)):
        width = plot.getViewBox().width()
        assert width > 200
        for curve in curves or plot.getPlotItem().listDataItems():
            shown = len(curve.getData()[0])
            assert shown >= min(n, width), (plot, shown, width)


def test_another_joint_is_fitted_afresh_not_kept_in_a_roomier_range(window, qtbot):
    session, plots = window.session, window.plots
    session.set_selection(["LeftUpLeg"])
    session.set_selection(["RightFoot"])  # the hip's range would hold it, loosely
    box = plots.channel_plot.getViewBox()
    drawn = np.concatenate([np.asarray(c.getData()[1]) for c in plots.inputs])
    low, high = box.viewRange()[1]
    assert low <= drawn.min() and drawn.max() <= high
    assert high - low <= (1 + 2 * 0.12) * np.ptp(drawn) + 1e-6


def test_the_legend_wraps_within_a_narrow_plot(window, qtbot):
    """On a 1024-px screen the plot is ~350 px wide: the legend and its note wrap onto
    lines that fit, none running past the label's edge."""
    from PySide6.QtGui import QTextDocument

    window.session.set_selection(["LeftUpLeg"])
    legend = window.plots.legend
    for width in (1000, 800):  # the window stops at its least width
        window.resize(width, 650)
        qtbot.wait(100)
        doc = QTextDocument()
        doc.setDocumentMargin(0)  # as a QLabel lays it out
        doc.setDefaultFont(legend.font())
        doc.setHtml(legend.text())
        doc.setTextWidth(legend.contentsRect().width())
        assert doc.idealWidth() <= legend.contentsRect().width() + 1, width
        assert doc.size().height() <= legend.height() + 1, width


def test_a_clip_of_a_few_frames_has_whole_frame_ticks_and_visible_curves(window, qtbot, tmp_path):
    """A 3-frame clip's axis read 0, 0.5, 1, 1.5; a 1-frame clip drew no curve at all."""
    from eqapp.core.motion.bvh import load_bvh, save_bvh
    from tests.conftest import CLIP_DIR
    from tests.qt.conftest import wait_output

    walk = load_bvh(CLIP_DIR / "cmu_02_01_walk.bvh")
    plot = window.plots.channel_plot.getPlotItem()
    for frames in (3, 1):
        path = tmp_path / f"short_{frames}.bvh"
        save_bvh(walk.with_channels(walk.channels[1 : 1 + frames]), path)
        before = window.session.output
        window.open_path(path)
        wait_output(qtbot, window, previous=before)
        window.session.set_selection(["LeftUpLeg"])
        axis = plot.getAxis("bottom")
        lo, hi = plot.getViewBox().viewRange()[0]
        ticks = [v for _gap, values in axis.tickValues(lo, hi, axis.width()) for v in values]
        assert ticks and all(float(v).is_integer() for v in ticks), ticks
        xs, ys = window.plots.inputs[0].getData()
        assert len(xs) >= 2 and np.ptp(xs) > 0 and np.isfinite(ys).all()  # a drawn line
        assert f"{frames} frame{'s' if frames > 1 else ''} ·" in window.status_units.text()
