"""`eqapp metrics`: a table, --json one object, and one line on stderr with exit 2 on errors."""

from __future__ import annotations

import json
import subprocess
import sys

import eqapp
from eqapp.cli import main

from .core._rectify_clips import clip_dir, long_steps

WALK = str(clip_dir() / "cmu_02_01_walk.bvh")


def test_table(capsys):
    assert main(["metrics", WALK]) == 0
    out = capsys.readouterr().out
    assert "foot slide, mean" in out and "cm/frame" in out
    assert "penetration, max" in out and "root travel" in out


def test_json_with_reference(tmp_path, capsys):
    edited = tmp_path / "edited.bvh"
    eqapp.save_bvh(long_steps("cmu_02_01_walk"), edited)
    assert main(["metrics", str(edited), "--reference", WALK, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["reference"] == WALK
    assert data["slide_mean_cm"] > 0.5 and data["deviation_legs_cm"] > 1


def test_errors_are_one_line_exit_2(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nnonsense\n")
    jog = str(clip_dir() / "cmu_unidentified_jog.bvh")
    for args in ([str(bad)], [WALK, "--reference", jog], [str(tmp_path / "missing.bvh")]):
        result = subprocess.run(
            [sys.executable, "-m", "eqapp", "metrics", *args],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert result.returncode == 2, result.stderr
        assert result.stderr.count("\n") == 1 and result.stderr.startswith("eqapp: error:")
        assert "Traceback" not in result.stderr
