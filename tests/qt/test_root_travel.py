"""The root travel in the window: a tree item of its own whose gains are the root's."""

from __future__ import annotations

import numpy as np

from eqapp.core.document.state import ROOT_TRAVEL
from eqapp.core.edit.equalizer import Equalizer
from tests.qt.conftest import wait_output


def test_the_root_travel_item_edits_root_gains_only(window, qtbot):
    session, tree = window.session, window.joint_tree
    before = session.output
    tree.tree.clearSelection()
    tree.root_item.setSelected(True)
    assert session.selected.root_travel and session.selection == ()
    assert window.equalizer.heading.text() == f"<b>{ROOT_TRAVEL}</b>"
    assert window.plots.joint == session.clip.skeleton.names[0]
    window.equalizer.sliders["A"].gain_set.emit(0.0)
    after = wait_output(qtbot, window, previous=before)
    assert session.state.equalize.root_gains == (("A", 0.0),)
    assert session.state.equalize.gains == ()
    eq = Equalizer(session.clip)
    ones = dict.fromkeys(eq.bands, 1.0)
    expected = eq.apply({}, root_gains={**ones, "A": 0.0})
    np.testing.assert_allclose(after.channels, expected.channels, atol=1e-12)
    travel = list(session.clip.skeleton.position_columns[0].values())
    assert np.abs(after.channels[:, travel] - before.channels[:, travel]).max() > 0.5
    matrix = window.matrix
    matrix._fill()
    assert matrix.joints[0] == ROOT_TRAVEL and matrix.item(0, 0).text() == "0.00"
    window.equalizer.reset.click()
    assert session.state.equalize.root_gains == ()
    tree.tree.clearSelection()
    assert not session.selected
