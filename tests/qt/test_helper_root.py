"""A rig whose root is a still helper (a game rig's "Reference" on the ground): the view
follows, faces and sets the ghost by the pelvis, and draws no bone up from the helper."""

from __future__ import annotations

import numpy as np

from eqapp.core.motion.bvh import save_bvh
from eqapp.render.composition import ghost_offset
from tests.qt.conftest import wait_output
from tests.zoo.rigs import build_rig


def _open(window, qtbot, tmp_path, recipe="game_inch_24"):
    rig = build_rig("cmu_02_01_walk", recipe)
    path = tmp_path / f"{recipe}.bvh"
    save_bvh(rig.motion, path)
    before = window.session.output
    assert window.open_path(path, ask=False)
    wait_output(qtbot, window, previous=before)
    return rig


def test_the_view_follows_the_pelvis_not_the_still_root(window, qtbot, tmp_path):
    _open(window, qtbot, tmp_path)
    session, view = window.session, window.viewport
    assert session.clip.skeleton.names[session.figure.body] == "Hips"
    points = session.original_points
    assert np.ptp(points[:, 0, 0]) + np.ptp(points[:, 0, 2]) < 1e-6  # the root stays put
    view.set_follow_root(True)
    first = view.camera.target.copy()
    session.set_frame(len(points) - 1)
    moved = view.camera.target - first
    walked = points[-1, session.figure.body] - points[0, session.figure.body]
    assert np.hypot(walked[0], walked[2]) > 100.0
    np.testing.assert_allclose(moved[[0, 2]], walked[[0, 2]], atol=1e-6)


def test_facing_and_the_ghost_come_from_the_pelvis(window, qtbot, tmp_path):
    _open(window, qtbot, tmp_path)
    session, view = window.session, window.viewport
    points, body = session.original_points, session.figure.body
    travel = points[-1, body] - points[0, body]
    assert view.facing_yaw() == np.arctan2(travel[0], travel[2])
    side = ghost_offset(points, body)
    assert abs(side @ travel) < 1e-6 * np.linalg.norm(travel) * np.linalg.norm(side)
    drawn = view.skeletons()[0][1]
    assert drawn[body] == -1  # no bone from the helper up to the hips
