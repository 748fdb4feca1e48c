"""eqapp.batch on a LocalCluster of two worker processes: outputs, report, resume, bad
files and a worker killed mid-batch."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import eqapp
from eqapp.batch.report import REPORT_CSV, REPORT_JSON
from eqapp.core.document import carry
from eqapp.core.document.recipe import run_recipe
from eqapp.core.motion.bvh import format_bvh, load_bvh
from tests.conftest import TINY, tiny_frames

from .conftest import LIBRARY, cut


def _applied(recipe_file: Path, clip: Path, tmp_path: Path, carried: bool = True) -> bytes:
    """What `eqapp apply` writes for the recipe with ``clip`` as its base; ``carried``: its
    bands first carried by frequency to the clip's rate (a batch's library mixes rates)."""
    recipe = json.loads(recipe_file.read_text())
    if carried:
        made_on = load_bvh(recipe["sources"][recipe["base"]]["path"])
        recipe = carry.carried(recipe, made_on, load_bvh(clip))
    recipe["sources"][recipe["base"]]["path"] = str(clip)
    return format_bvh(run_recipe(recipe)).encode("utf-8")


def _outputs(out: Path) -> list[str]:
    return sorted(p.relative_to(out).as_posix() for p in out.rglob("*.bvh"))


def test_outputs_mirror_the_tree_and_equal_apply_per_clip(library, recipe_file, client, tmp_path):
    out = tmp_path / "out"
    report = eqapp.batch(recipe_file, [library], out, client=client)
    assert report.ok and report.count("ok") == len(LIBRARY)
    assert _outputs(out) == sorted(LIBRARY)
    for rel in LIBRARY:
        assert (out / rel).read_bytes() == _applied(recipe_file, library / rel, tmp_path), rel
    # the 100 fps clip's bands are not the 120 fps recipe clip's: as written, they would differ
    louise = library / "optitrack/louise.bvh"
    assert (out / "optitrack/louise.bvh").read_bytes() != _applied(
        recipe_file, louise, tmp_path, carried=False
    )
    assert (out / "cmu/walk.bvh").read_bytes() == _applied(
        recipe_file, library / "cmu/walk.bvh", tmp_path, carried=False
    )
    row = report.clips[0]
    assert row.frames == 120 and row.seconds > 0
    assert row.after["slide_mean_cm"] != row.before["slide_mean_cm"]
    assert "pelvis_drop_cm" in row.after and "pelvis_drop_cm" not in row.before


def test_the_report_is_written_as_csv_and_json(library, recipe_file, client, tmp_path):
    out = tmp_path / "out"
    report = eqapp.batch(recipe_file, [library / "cmu"], out, client=client)
    data = json.loads((out / REPORT_JSON).read_text())
    assert data["counts"] == {"ok": 3, "failed": 0, "skipped": 0, "cancelled": 0}
    assert data["rectify"] is False is report.repaired  # the fixture's recipe: rectify off
    assert [Path(c["input"]).name for c in data["clips"]] == [
        "forward.bvh", "mj_scaled_m.bvh", "walk.bvh"
    ]  # fmt: skip
    import csv

    with open(out / REPORT_CSV, newline="") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
    assert reader.fieldnames[:4] == ["input", "output", "status", "error"]
    first = rows[0]
    assert first["status"] == "ok"
    expected = report.clips[0].after["float_mean_mm"]
    assert float(first["after_float_mean_mm"]) == pytest.approx(expected, rel=1e-5)
    # cgspeed's walks keep their T-pose first frame: a note says so, as eqapp info does
    notes = {Path(r["input"]).name: r["notes"] for r in rows}
    assert "T-pose" in notes["forward.bvh"] and "T-pose" in notes["walk.bvh"]
    assert notes["mj_scaled_m.bvh"] == ""
    assert data["clips"][0]["notes"] == report.clips[0].notes != []
    summary = report.summary()
    assert summary.startswith("3 ok, 0 failed, 0 skipped") and "pelvis drop cm" in summary
    assert "2 ok clip(s) have notes" in summary
    assert "the feet not repaired" in summary


def test_a_corrupt_file_fails_alone_with_one_line(library, recipe_file, client, tmp_path):
    lib = tmp_path / "lib"
    shutil.copytree(library / "cmu", lib)
    (lib / "broken.bvh").write_text(TINY.replace("CHANNELS 3", "CHANNELS 3x"))
    out = tmp_path / "out"
    report = eqapp.batch(recipe_file, [lib], out, client=client)
    assert (report.count("ok"), report.count("failed"), report.exit_code) == (3, 1, 1)
    bad = next(c for c in report.clips if c.status == "failed")
    assert bad.input.endswith("broken.bvh")
    assert bad.error.startswith("broken.bvh:9: expected a channel count")
    assert "\n" not in bad.error
    assert _outputs(out) == ["jumps/forward.bvh", "mj_scaled_m.bvh", "walk.bvh"]
    assert f"FAILED {bad.input}: {bad.error}" in report.summary()


def test_a_clip_without_legs_succeeds_with_empty_metrics(recipe_file, client, tmp_path):
    (tmp_path / "lib").mkdir()
    # 64 frames: the recipe's 3 levels need that many (pywt's maximum level for db4)
    (tmp_path / "lib" / "no_legs.bvh").write_text(tiny_frames(64))
    recipe = json.loads(recipe_file.read_text())
    recipe["operations"] = recipe["operations"][:1]  # no texture: it needs joints below Hips
    report = eqapp.batch(recipe, [tmp_path / "lib"], tmp_path / "out", client=client)
    (row,) = report.clips
    assert (row.status, row.before, row.after) == ("ok", {}, {})
    assert (tmp_path / "out" / "no_legs.bvh").is_file()


def test_resume_skips_what_is_up_to_date(library, recipe_file, client, tmp_path):
    lib = tmp_path / "lib"
    shutil.copytree(library / "cmu", lib)
    out = tmp_path / "out"
    eqapp.batch(recipe_file, [lib], out, client=client)
    again = eqapp.batch(recipe_file, [lib], out, client=client, resume=True)
    assert again.count("skipped") == 3 and again.count("ok") == 0
    # a changed input, and an output edited by hand, are done again; the rest stay skipped
    shutil.copy(library / "neuron" / "idle.bvh", lib / "walk.bvh")
    (out / "jumps" / "forward.bvh").write_text("edited")
    third = eqapp.batch(recipe_file, [lib], out, client=client, resume=True)
    status = {Path(c.input).name: c.status for c in third.clips}
    assert status == {"forward.bvh": "ok", "mj_scaled_m.bvh": "skipped", "walk.bvh": "ok"}
    # another recipe (here: rectify turned on) makes every output stale
    fourth = eqapp.batch(recipe_file, [lib], out, client=client, resume=True, rectify=True)
    assert fourth.count("ok") == 3


def test_a_dry_run_writes_nothing(library, recipe_file, tmp_path):
    report = eqapp.batch(recipe_file, [library], tmp_path / "out", dry_run=True)
    assert report.count("planned") == len(LIBRARY)
    assert not (tmp_path / "out").exists()


def test_a_killed_worker_leaves_no_half_written_output(library, recipe_file, client, tmp_path):
    lib = tmp_path / "lib"
    lib.mkdir()
    for i in range(8):
        shutil.copy(library / "cmu" / "walk.bvh", lib / f"walk{i}.bvh")
    out = tmp_path / "out"
    pids = list(client.run(os.getpid).values())
    killed = []

    def kill_one(result) -> None:
        if not killed:  # after the first clip: both workers hold clips in flight
            killed.append(pids[0])
            os.kill(pids[0], signal.SIGKILL)

    report = eqapp.batch(recipe_file, [lib], out, client=client, on_result=kill_one)
    client.wait_for_workers(2, timeout=60)  # the nanny restarts it, for the next tests
    assert killed and pids[0] not in client.run(os.getpid).values()
    assert len(report.clips) == 8
    assert {c.status for c in report.clips} <= {"ok", "failed"}
    done = sorted(Path(c.output).name for c in report.clips if c.status == "ok")
    assert _outputs(out) == done
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]
    expected = _applied(recipe_file, library / "cmu" / "walk.bvh", tmp_path)
    for name in done:
        assert (out / name).read_bytes() == expected, name


def test_eqapp_apply_writes_the_same_bytes(library, recipe_file, tmp_path):
    """The batch's reference above is what the `eqapp apply` command itself writes."""
    recipe = json.loads(recipe_file.read_text())
    clip = library / "cmu" / "walk.bvh"
    recipe["sources"][recipe["base"]]["path"] = str(clip)
    (tmp_path / "r.json").write_text(json.dumps(recipe))
    done = subprocess.run(
        [sys.executable, "-m", "eqapp", "apply", tmp_path / "r.json", "-o", tmp_path / "a.bvh"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "a.bvh").read_bytes() == _applied(recipe_file, clip, tmp_path)


def test_a_recipe_named_for_one_rig_runs_on_a_library_of_others(recipe_file, client, tmp_path):
    """The recipe names its base's joints (LeftHip, LeftKnee); Unreal and MakeHuman clips
    get them by role."""
    from eqapp.core.motion.bvh import load_bvh, save_bvh
    from tests.zoo.rigs import zoo_rigs

    recipe = json.loads(recipe_file.read_text())
    legs = ("LeftHip", "RightHip", "LeftKnee", "RightKnee")
    recipe["operations"] = [{"op": "equalize", "gains": {j: {"A": 1.5} for j in legs}}]
    rigs = {r.name.split("/")[1]: r for r in zoo_rigs("cmu_02_01_walk")}
    lib = tmp_path / "lib"
    lib.mkdir()
    for name in ("unreal_z_cm", "makehuman_inch"):
        save_bvh(rigs[name].motion, lib / f"{name}.bvh")
    report = eqapp.batch(recipe, [lib], tmp_path / "out", client=client)
    assert sorted(row.status for row in report.clips) == ["ok", "ok"], report.clips
    for name, thigh in (("unreal_z_cm", "thigh_l"), ("makehuman_inch", "lhip")):
        before, after = rigs[name].motion, load_bvh(tmp_path / "out" / f"{name}.bvh")
        sk = before.skeleton
        moved = {sk.names[j] for j in range(sk.n_joints) if _turned(before, after, j)}
        assert thigh in moved and sk.names[0] not in moved, (name, sorted(moved))


def _turned(before, after, joint: int) -> bool:
    cols = before.skeleton.rotation_columns[joint]
    return bool(np.abs(after.channels[:, cols] - before.channels[:, cols]).max() > 1e-3)


def test_the_recipe_clips_frames_and_contacts_stay_its_own(recipe_file, client, tmp_path):
    """A recipe saved from the window keeps the frames of its clip (the calibration frame
    trimmed) and contacts set by hand on its timeline: another clip is read whole and its
    contacts detected; the recipe's own clip, in the library too, runs as made."""
    recipe = json.loads(recipe_file.read_text())
    base = Path(recipe["sources"]["base"]["path"])
    recipe["sources"]["base"]["frames"] = [1, 100]
    contacts = [{"foot": "left", "start": 0, "end": 20}, {"foot": "right", "start": 30, "end": 50}]
    recipe["rectify"] = {"enabled": True, "contacts": contacts}
    made = tmp_path / "made.json"
    made.write_text(json.dumps(recipe))
    library = tmp_path / "library"
    cut("cmu_02_01_walk", library / "long.bvh", frames=200)  # the texture warps within 2x
    cut("cmu_unidentified_jog", library / "short.bvh", frames=86)
    shutil.copy(base, library / "own.bvh")
    out = tmp_path / "out"
    report = eqapp.batch(made, [library], out, client=client)
    assert report.ok, report.summary()
    assert {Path(c.input).name: c.frames for c in report.clips} == {
        "long.bvh": 200, "short.bvh": 86, "own.bvh": 100
    }  # fmt: skip
    whole = json.loads(made.read_text())
    del whole["sources"]["base"]["frames"]
    whole["rectify"]["contacts"] = "auto"
    whole_file = tmp_path / "whole.json"
    whole_file.write_text(json.dumps(whole))
    for name in ("long.bvh", "short.bvh"):
        assert (out / name).read_bytes() == _applied(whole_file, library / name, tmp_path), name
    assert (out / "own.bvh").read_bytes() == _applied(made, library / "own.bvh", tmp_path)


def test_stop_sends_no_more_clips_and_reports_the_rest_cancelled(
    library, recipe_file, client, tmp_path
):
    out = tmp_path / "out"
    seen = []
    report = eqapp.batch(
        recipe_file, [library], out, client=client, on_result=seen.append, stop=lambda: bool(seen)
    )
    statuses = [c.status for c in report.clips]
    assert statuses.count("ok") >= 1 and statuses.count("cancelled") >= 1, statuses
    assert set(statuses) <= {"ok", "cancelled"}
    assert len(_outputs(out)) == statuses.count("ok")  # nothing cancelled was written
    assert "cancelled" in report.summary()
