"""Nothing lost (issue 13): save during a drag, autosave and recovery, signals, files that
change on disk, loads off the UI thread."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import shiboken6
from PySide6.QtWidgets import QMessageBox

from eqapp.core.document.sources import stamp_file
from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.motion.bvh import load_bvh
from eqapp.qt.band_slider import gain_to_position, position_to_gain
from eqapp.resources import sample_clip
from tests.qt.conftest import LEGS, wait_output

REPO = Path(__file__).resolve().parents[2]


def legs_output(clip, gain: float):
    eq = Equalizer(clip)
    return eq.apply({j: {"A": gain} for j in LEGS}, root_gains=dict.fromkeys(eq.bands, 1.0))


def button(box: QMessageBox, text: str):
    return next(b for b in box.buttons() if b.text() == text)


def test_save_during_a_drag_writes_the_newest_state(window, qtbot, tmp_path):
    session = window.session
    session.set_selection(LEGS)
    slider = window.equalizer.sliders["A"].slider
    slider.setSliderDown(True)
    positions = np.linspace(slider.value(), gain_to_position(1.8), 8).astype(int)[1:]
    for position in positions:
        slider.setValue(int(position))  # no event processing between: the worker lags
    assert session.busy  # the newest result has not come back to the UI thread
    newest = round(position_to_gain(int(positions[-1])), 3)
    previous = round(position_to_gain(int(positions[-2])), 3)
    assert session.gain("LeftUpLeg", "A") == newest
    out = tmp_path / "during_drag.bvh"
    assert window.save_to(out)
    saved = load_bvh(out).channels
    np.testing.assert_allclose(saved, legs_output(session.clip, newest).channels, atol=1e-5)
    assert np.abs(saved - legs_output(session.clip, previous).channels).max() > 1e-3
    assert not session.dirty
    slider.setValue(int(positions[-1]) + 20)  # the drag goes on: that state is not saved
    assert session.dirty
    slider.setSliderDown(False)
    assert window.undo.undoText() == "Drag A" and window.undo.count() == 2
    wait_output(qtbot, window)


def test_autosave_after_a_change_and_a_clean_close_removes_it(window, qtbot):
    saver = window.autosave
    saver.timer.setInterval(50)
    assert not saver.path.exists()
    window.session.set_selection(LEGS)
    window.equalizer.sliders["A"].gain_set.emit(1.5)
    qtbot.waitUntil(saver.path.exists, timeout=5000)
    data = json.loads(saver.path.read_text())
    assert data["dirty"] and data["index"] == 1 and len(data["history"]) == 2
    assert data["history"][1]["gains"]["LeftLeg"] == {"A": 1.5}
    assert data["recipe"]["operations"][0]["gains"]["LeftLeg"] == {"A": 1.5}
    assert data["clip"] == str(sample_clip().resolve())
    window.session.mark_saved()
    window.close()
    assert not saver.path.exists()


def test_a_lone_change_is_written_soon_and_a_long_drag_within_the_interval(window, qtbot):
    saver = window.autosave
    saver.save_now()  # what opening the clip left pending, out of the way
    saver.path.unlink()
    saver.timer.setInterval(60_000)
    saver.quiet.setInterval(100)
    window.session.set_selection(LEGS)
    window.equalizer.sliders["A"].gain_set.emit(1.3)  # one change, then nothing
    qtbot.waitUntil(saver.path.exists, timeout=3000)
    assert json.loads(saver.path.read_text())["current"]["gains"]["LeftLeg"] == {"A": 1.3}
    saver.path.unlink()
    saver.timer.setInterval(400)
    saver.quiet.setInterval(300)
    slider = window.equalizer.sliders["A"].slider
    slider.setSliderDown(True)
    steps = 0
    while steps < 40 and not saver.path.exists():  # a change every 40 ms: never quiet
        slider.setValue(slider.value() + 1)
        qtbot.wait(40)
        steps += 1
    assert saver.path.exists() and steps < 40  # written by the interval, during the drag
    slider.setSliderDown(False)
    wait_output(qtbot, window)


def dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def left_behind(window, folder: Path) -> Path:
    """An autosave as a crashed eqapp leaves it: this window's, under a dead pid."""
    path = window.autosave.save_now()
    orphan = folder / f"session-{dead_pid()}.json"
    shutil.copy(path, orphan)
    return orphan


def test_recovery_after_a_crash_restores_the_edit_and_its_undo_history(
    window, qtbot, autosave_folder
):
    session = window.session
    session.set_selection(LEGS)
    for gain in (1.2, 1.6, 2.0):
        window.equalizer.sliders["A"].gain_set.emit(gain)
    window.undo.undo()  # the position in the history is recovered too: 1.6, with 2.0 to redo
    orphan = left_behind(window, autosave_folder)
    edited = session.state
    window.open_path(sample_clip())  # a fresh start: the sample, unedited
    wait_output(qtbot, window)
    assert session.gain("LeftLeg", "A") == 1.0
    box = window.offer_recovery()
    assert "Recover the unsaved edits of sample_walk.bvh (3 undo steps)" in box.text()
    button(box, "Recover").click()
    assert session.state.edit_key() == edited.edit_key() and session.dirty
    assert not orphan.exists()
    window.undo.redo()
    assert session.gain("LeftLeg", "A") == 2.0
    for _ in range(3):
        window.undo.undo()
    assert session.gain("LeftLeg", "A") == 1.0 and not session.dirty
    wait_output(qtbot, window)


def test_recovery_declined_removes_the_file_and_unedited_sessions_are_not_offered(
    window, autosave_folder
):
    orphan = left_behind(window, autosave_folder)  # nothing edited yet
    assert window.offer_recovery() is None and not orphan.exists()
    window.session.set_selection(LEGS)
    window.equalizer.sliders["A"].gain_set.emit(1.5)
    orphan = left_behind(window, autosave_folder)
    (autosave_folder / f"session-{os.getpid()}.json").unlink()  # ours is never offered
    box = window.offer_recovery()
    assert "(1 undo step)?" in box.text()
    button(box, "Discard").click()
    assert not orphan.exists() and window.offer_recovery() is None


def caught(pid: int, signum: int) -> bool:
    """Whether the process has a handler for ``signum`` (Linux: /proc/PID/status)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    mask = next(int(line.split()[1], 16) for line in status.splitlines() if "SigCgt" in line)
    return bool(mask & (1 << (signum - 1)))


def start_app(tmp_path, *args) -> subprocess.Popen:
    env = {**os.environ, "EQAPP_AUTOSAVE_DIR": str(tmp_path / "auto"), "PYTHONPATH": str(REPO)}
    return subprocess.Popen(
        [sys.executable, "-m", "eqapp", "--no-play", *args],
        env=env,
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def stop(app: subprocess.Popen, signum: int) -> tuple[int, str]:
    """Send ``signum`` once eqapp handles signals (SIGHUP is installed last; SIGINT, which
    Python catches from the start, would be too early a sign)."""
    deadline = time.monotonic() + 60
    while not caught(app.pid, signal.SIGHUP) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    app.send_signal(signum)
    _, err = app.communicate(timeout=60)
    return app.returncode, err


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_and_sighup_autosave_and_exit_cleanly(tmp_path, signum):
    app = start_app(tmp_path)  # the bundled sample, opened before signals are acted on
    code, err = stop(app, signum)
    assert code == 0, err
    (saved,) = (tmp_path / "auto").glob("session-*.json")
    data = json.loads(saved.read_text())
    assert data["clip"] == str(sample_clip().resolve()) and data["pid"] == app.pid
    assert data["recipe"]["sources"]["clip"]["sha256"] == stamp_file(sample_clip()).sha256
    assert data["history"][0]["gains"] == {} and not data["dirty"]
    assert "Traceback" not in err


def test_a_file_given_at_start_is_read_in_the_background(qtbot, settings, tmp_path):
    from eqapp.app import build_window

    clip = tmp_path / "walk.bvh"
    shutil.copy(sample_clip(), clip)
    win = build_window(clip, play=True, settings=settings, background=True)
    try:
        assert win.session.clip is None and win.loader.busy  # the window is up already
        qtbot.waitUntil(lambda: win.session.clip_path == clip, timeout=10000)
        assert win.timeline.playing
        wait_output(qtbot, win)
    finally:
        win.timeline.set_playing(False)
        win.session.mark_saved()
        win.close()
        win.session.runner.shutdown()
        shiboken6.delete(win)  # now, while the X server is still there (see conftest)


def test_sigint_closes_like_the_close_box(tmp_path):
    app = start_app(tmp_path)
    code, err = stop(app, signal.SIGINT)
    assert code == 0 and "KeyboardInterrupt" not in err and "Traceback" not in err, err
    assert list((tmp_path / "auto").glob("session-*.json")) == []  # a clean close


def test_a_clip_changed_on_disk_is_said_and_reloads_keeping_the_edit(window, qtbot, tmp_path):
    clip = tmp_path / "walk.bvh"
    shutil.copy(sample_clip(), clip)
    assert window.open_path(clip)
    wait_output(qtbot, window)
    window.session.set_selection(LEGS)
    window.equalizer.sliders["A"].gain_set.emit(1.5)
    clip.write_bytes(clip.read_bytes())  # rewritten with the same bytes: no news
    qtbot.wait(600)
    assert window.prompt is None
    lines = clip.read_text().splitlines()
    frames = int(lines[lines.index("MOTION") + 1].split()[1])
    lines[lines.index("MOTION") + 1] = f"Frames: {frames - 40}"
    clip.write_text("\n".join(lines[:-40]) + "\n")
    qtbot.waitUntil(lambda: window.prompt is not None, timeout=5000)
    assert "walk.bvh changed on disk" in window.statusBar().currentMessage()
    button(window.prompt, "Reload").click()
    qtbot.waitUntil(lambda: window.session.clip.n_frames == frames - 40, timeout=10000)
    assert window.session.gain("LeftLeg", "A") == 1.5
    clip.unlink()
    qtbot.waitUntil(lambda: "deleted" in window.statusBar().currentMessage(), timeout=5000)
    assert window.prompt is not None and window.session.clip.n_frames == frames - 40
    wait_output(qtbot, window)


def test_a_recipe_whose_clip_changed_asks_before_opening(window, qtbot, tmp_path):
    clip = tmp_path / "walk.bvh"
    shutil.copy(sample_clip(), clip)
    assert window.open_path(clip)
    wait_output(qtbot, window)
    recipe = tmp_path / "edit.json"
    assert window.save_recipe_to(recipe)
    clip.write_bytes(clip.read_bytes().replace(b"Time: .0083333", b"Time: .0083334", 1))
    asked = []
    window.confirm = lambda title, text: asked.append(text) or False
    assert not window.open_recipe(recipe)
    assert "walk.bvh changed since the recipe was saved" in asked[0]
    window.confirm = lambda title, text: True
    assert window.open_recipe(recipe)
    wait_output(qtbot, window)


def test_a_slow_load_shows_progress_and_cancel_keeps_the_clip(window, qtbot, tmp_path):
    release = threading.Event()
    shown = window.session.clip

    def slow(path):
        release.wait(10)
        return window.session.load(sample_clip())

    window._open(tmp_path / "slow.bvh", slow, "Cannot open", background=True)
    qtbot.waitUntil(lambda: window.loader.progress is not None, timeout=3000)
    assert window.session.clip is shown  # the previous clip stays until the new one is ready
    from PySide6.QtWidgets import QPushButton

    (cancel,) = [b for b in window.loader.progress.findChildren(QPushButton)]
    cancel.click()
    assert not window.loader.busy and window.loader.progress is None
    release.set()
    qtbot.wait(300)
    assert window.session.clip is shown and window.undo.count() == 1


def test_a_bad_file_in_the_background_shows_one_line_and_keeps_the_clip(window, qtbot, tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xrotation Yrotation\n")
    shown = window.session.clip
    assert window.open_path(bad, background=True)
    qtbot.waitUntil(lambda: window.last_error is not None, timeout=5000)
    assert "\n" not in window.last_error and "bad.bvh:5:" in window.last_error
    assert window.session.clip is shown and not window.loader.busy


def test_an_autosave_that_cannot_be_written_says_so_and_the_window_goes_on(window, qtbot, tmp_path):
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("")
    window.autosave.folder = blocker
    window.autosave.path = blocker / "session-1.json"
    window.session.set_selection(LEGS)
    window.equalizer.sliders["A"].gain_set.emit(1.5)
    assert window.autosave.save_now() is None
    qtbot.waitUntil(lambda: "Autosave failed" in window.statusBar().currentMessage(), timeout=3000)
    assert window.session.gain("LeftLeg", "A") == 1.5


def test_save_recipe_asks_before_replacing_a_clip(window, tmp_path):
    # the window fixture answers "no" to every confirmation
    clip = window.session.clip_path
    before = clip.read_bytes()
    assert not window.save_recipe_to(clip)
    assert clip.read_bytes() == before
    other = tmp_path / "walk_copy.bvh"
    other.write_bytes(before)
    link = tmp_path / "hard.json"
    link.hardlink_to(other)
    assert not window.save_recipe_to(other) and not window.save_recipe_to(link)
    assert other.read_bytes() == before
    fresh = tmp_path / "edit.json"
    assert window.save_recipe_to(fresh)
    assert fresh.read_text().lstrip().startswith("{")
    window.confirm = lambda *args: True
    assert window.save_recipe_to(other)
    assert other.read_text().lstrip().startswith("{")


def test_a_blend_clip_gone_since_the_crash_leaves_the_rest_of_the_edit_recovered(
    window, qtbot, autosave_folder, tmp_path, clip
):
    """The jog a blend read was moved away before the restart: recovery failed whole
    ("No such file"), losing the gains too; now only the blend is left out, and said."""
    from eqapp.core.document.operations import Blend
    from tests.qt.test_method_operations import _add, _open_source

    session = window.session
    session.set_selection(LEGS)
    window.equalizer.sliders["A"].gain_set.emit(1.6)
    jog = tmp_path / "jog_take.bvh"
    shutil.copy(clip("cmu_unidentified_jog"), jog)
    _add(window, qtbot, "Blend")
    _open_source(window, qtbot, window.operations.panels[Blend].add_clip, jog)
    assert [op.op for op in session.state.operations] == ["equalize", "blend"]
    orphan = left_behind(window, autosave_folder)
    jog.unlink()
    window.open_path(sample_clip())
    wait_output(qtbot, window)
    button(window.offer_recovery(), "Recover").click()
    assert [op.op for op in session.state.operations] == ["equalize"]
    assert session.gain("LeftLeg", "A") == 1.6 and session.dirty
    assert "jog_take.bvh" in window.last_error and "moved or deleted" in window.last_error
    assert not orphan.exists()
    wait_output(qtbot, window)


def test_the_operations_reading_a_gone_clip_go_and_the_active_one_follows(tmp_path):
    from eqapp.qt.autosave import without_missing_sources

    here = tmp_path / "here.bvh"
    here.write_text("x")
    record = {
        "operations": [
            {"op": "equalize", "gains": {}},
            {"op": "texture", "texture": "gone"},
            {"op": "blend", "clips": ["this clip", "here"]},
        ],
        "sources": {"gone": str(tmp_path / "gone.bvh"), "here": str(here)},
        "source_frames": {"gone": [0, 9]},
        "active": 2,
    }
    data = {"history": [dict(record, active=1)], "current": record}
    out, gone = without_missing_sources(data)
    assert gone == ["gone.bvh"]
    assert [op["op"] for op in out["current"]["operations"]] == ["equalize", "blend"]
    assert out["current"]["active"] == 1 and out["history"][0]["active"] == 0
    assert out["current"]["sources"] == {"here": str(here)}
    assert out["current"]["source_frames"] == {}
    assert without_missing_sources(out) == (out, [])


def test_a_clip_moved_since_the_crash_is_asked_for_and_its_edit_recovered(
    window, qtbot, autosave_folder, tmp_path
):
    """The clip itself was moved (a folder renamed): recovery said 'No such file'; it asks
    where the clip is now, and declining keeps the autosave for the next start."""
    walk = tmp_path / "shoot" / "walk.bvh"
    walk.parent.mkdir()
    shutil.copy(sample_clip(), walk)
    assert window.open_path(walk)
    wait_output(qtbot, window)
    window.session.set_selection(LEGS)
    window.equalizer.sliders["A"].gain_set.emit(1.4)
    orphan = left_behind(window, autosave_folder)
    moved = tmp_path / "shoot_final" / "walk.bvh"
    walk.parent.rename(moved.parent)
    window.open_path(sample_clip())
    wait_output(qtbot, window)
    asked = []
    window.locate_clip = lambda name: asked.append(name) or ""
    button(window.offer_recovery(), "Recover").click()
    assert asked == ["walk.bvh"] and orphan.exists()  # not said: kept for next time
    assert window.session.gain("LeftLeg", "A") == 1.0
    window.locate_clip = lambda name: str(moved)
    button(window.offer_recovery(), "Recover").click()
    assert window.session.clip_path == moved and window.session.gain("LeftLeg", "A") == 1.4
    assert not orphan.exists()
    wait_output(qtbot, window)
