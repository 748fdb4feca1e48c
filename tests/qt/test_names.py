"""Names shown without a namespace every joint shares, and the window showing them."""

from __future__ import annotations

import re

import pytest

from eqapp.qt.names import shown, shown_names
from tests.qt.conftest import wait_output


@pytest.mark.parametrize(
    ("names", "expected"),
    [
        (("mixamorig:Hips", "mixamorig:LeftUpLeg"), ("Hips", "LeftUpLeg")),
        (("Character1:Ref:Hips", "Character1:Ref:Spine"), ("Hips", "Spine")),
        (("A:Hips", "B:Hips"), ("A:Hips", "B:Hips")),  # no shared namespace
        (("rig:Hips", "rig:Spine", "Hips"), ("rig:Hips", "rig:Spine", "Hips")),  # not all
        (("ns:", "ns:Hips"), ("ns:", "ns:Hips")),  # one would be empty
        (("Hips", "LeftUpLeg"), ("Hips", "LeftUpLeg")),
        (("CC_Base_Hip", "CC_Base_Pelvis"), ("CC_Base_Hip", "CC_Base_Pelvis")),  # not a namespace
    ],
)
def test_only_a_namespace_every_joint_shares_is_left_out(names, expected):
    assert tuple(shown_names(names).values()) == expected
    assert shown(None, "Root travel") == "Root travel"


def _namespaced(path, prefix: str, out):
    """The clip at ``path`` with every joint's name in ``prefix``'s namespace."""
    joint = re.compile(r"^(\s*(?:ROOT|JOINT)\s+)(\S+)", re.M)
    out.write_text(joint.sub(rf"\g<1>{prefix}\2", path.read_text()))
    return out


def test_the_window_shows_short_names_and_keeps_the_full_ones(window, qtbot, tmp_path, clip):
    path = _namespaced(clip("cmu_02_01_walk"), "mixamorig:", tmp_path / "ns.bvh")
    assert window.open_path(path)
    wait_output(qtbot, window)
    item = window.joint_tree.items["mixamorig:LeftUpLeg"]
    assert item.text(0) == "LeftUpLeg" and "mixamorig:LeftUpLeg" in item.toolTip(0)
    window.joint_tree.filter.setText("mixamorig:LeftUp")  # the full name filters too
    assert not item.isHidden()
    window.joint_tree.filter.setText("leftup")
    assert not item.isHidden() and window.joint_tree.items["mixamorig:Hips"].isHidden() is False
    window.session.set_selection(["mixamorig:LeftUpLeg", "mixamorig:LeftLeg"])
    qtbot.wait(50)
    heading = window.equalizer.heading.text()
    assert "LeftUpLeg, LeftLeg" in heading and "mixamorig" not in heading
    matrix = window.matrix
    matrix._rebuild()
    rows = [matrix.verticalHeaderItem(r).text() for r in range(matrix.rowCount())]
    assert "LeftUpLeg" in rows and not any("mixamorig" in r for r in rows)
    assert "mixamorig" not in window.plots.title.text()
    assert window.session.selection == ("mixamorig:LeftUpLeg", "mixamorig:LeftLeg")
