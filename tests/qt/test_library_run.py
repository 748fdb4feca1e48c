"""File ▸ Apply Edit to Clips…: the window's edit over a library, as `eqapp batch` runs it,
in the real window with a real local Dask cluster (started and stopped by the batch)."""

from __future__ import annotations

import json
import shutil

import numpy as np

from eqapp.core.document.recipe import run_recipe
from eqapp.core.motion.bvh import format_bvh, load_bvh, save_bvh
from eqapp.qt import library_run
from tests.conftest import CLIP_DIR
from tests.qt.conftest import wait_output


def _preset(window, name: str):
    return next(p for _a, p in window.preset_actions if p.name == name)


def _library(tmp_path):
    """Two clips of other rigs and lengths, and a file that is not BVH."""
    from tests.zoo.rigs import build_rig

    folder = tmp_path / "library"
    folder.mkdir()
    jog = load_bvh(CLIP_DIR / "cmu_unidentified_jog.bvh")
    save_bvh(jog.with_channels(jog.channels[:90]), folder / "jog.bvh")
    unreal = build_rig("cmu_02_01_walk", "unreal_z_cm").motion
    save_bvh(unreal.with_channels(unreal.channels[:150]), folder / "walk_unreal.bvh")
    (folder / "broken.bvh").write_text("HIERARCHY\nROOT Hips\n{\n")
    return folder


def test_the_edit_on_screen_runs_over_clips_of_other_rigs(window, qtbot, tmp_path):
    before = window.session.output
    window.apply_preset(_preset(window, "Longer steps"))
    wait_output(qtbot, window, previous=before)
    folder = _library(tmp_path)
    inputs = sorted(folder.iterdir())
    out = tmp_path / "out"
    dialog = library_run.start(window, inputs, out, workers=1)
    assert dialog is not None and dialog.isVisible()
    qtbot.waitUntil(lambda: dialog.report is not None or bool(dialog.error), timeout=120_000)
    assert dialog.error == ""
    rows = {r.input.rsplit("/", 1)[-1]: r for r in dialog.report.clips}
    assert {n: r.status for n, r in rows.items()} == {
        "broken.bvh": "failed", "jog.bvh": "ok", "walk_unreal.bvh": "ok"
    }  # fmt: skip
    assert dialog.rows.count() == 3 and dialog.close_button.isEnabled()
    # the jog keeps cgspeed's T-pose first frame: its row says there is a note, its tooltip
    # gives it; the Unreal-style walk has none
    items = {dialog.rows.item(k).text().split()[1]: dialog.rows.item(k) for k in range(3)}
    assert "note:" in items["jog.bvh"].text() and "T-pose" in items["jog.bvh"].toolTip()
    assert "note" not in items["walk_unreal.bvh"].text()
    assert "1 failed" in dialog.summary.text()
    assert (out / "batch_report.csv").exists()
    # each output is the window's recipe run on that clip, whole, its joints carried by role
    recipe = window.session.to_recipe(None)
    for name, frames in (("jog.bvh", 90), ("walk_unreal.bvh", 150)):
        assert rows[name].frames == frames
        written = load_bvh(out / name)
        assert written.n_frames == frames
        original = load_bvh(folder / name)
        assert not np.allclose(written.channels, original.channels, atol=1e-3), name
    mine = dict(recipe, sources=dict(recipe["sources"]))
    base = mine["base"]
    mine["sources"][base] = {"path": str(folder / "jog.bvh")}
    assert (out / "jog.bvh").read_text() == format_bvh(run_recipe(mine))
    dialog.accept()


def test_nothing_runs_when_an_output_would_overwrite_an_input(window, qtbot, tmp_path):
    """The output folder is the clips' own: every output would replace its input."""
    errors = []
    window.show_error = lambda title, text: errors.append(text)
    folder = tmp_path / "clips"
    folder.mkdir()
    shutil.copy(CLIP_DIR / "cmu_02_01_walk.bvh", folder / "walk.bvh")
    before = (folder / "walk.bvh").read_bytes()
    assert library_run.start(window, [folder / "walk.bvh"], folder) is None
    assert len(errors) == 1 and "\n" not in errors[0] and "walk.bvh" in errors[0], errors
    assert (folder / "walk.bvh").read_bytes() == before
    assert sorted(p.name for p in folder.iterdir()) == ["walk.bvh"]
    json.dumps(errors)  # plain text
