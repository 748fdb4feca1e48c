import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from eqapp.core.motion.bvh import load_bvh
from tests.conftest import tiny_frames

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "resources" / "recipes" / "longer_steps.json"


def _eqapp(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "eqapp", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=120,
    )


def test_apply_writes_the_bvh(tmp_path):
    out = tmp_path / "longer.bvh"
    result = _eqapp("apply", EXAMPLE, "-o", out, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    edited = load_bvh(out)
    walk = load_bvh(REPO / "resources" / "clips" / "sample_walk.bvh")
    assert edited.n_frames == walk.n_frames
    assert not np.allclose(edited.channels, walk.channels)


def test_apply_error_is_one_line_and_exit_2(tmp_path):
    recipe = json.loads(EXAMPLE.read_text())
    recipe["operations"][0]["gains"]["LeftUpLeg"] = {"Z": 1.5}
    recipe["sources"]["walk"]["path"] = str(REPO / "resources" / "clips" / "sample_walk.bvh")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(recipe))
    out = tmp_path / "out.bvh"
    result = _eqapp("apply", bad, "-o", out)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1
    assert lines[0] == (
        f"eqapp: error: {bad}: operations[0].gains.LeftUpLeg.Z: unknown band 'Z'; "
        "bands are A, D4..D1"
    )
    assert not out.exists()


def _no_legs_recipe(tmp_path, rectify: bool) -> Path:
    (tmp_path / "torso.bvh").write_text(tiny_frames(3))
    recipe = {
        "eqapp_recipe": 1,
        "sources": {"torso": {"path": "torso.bvh"}},
        "base": "torso",
        "operations": [{"op": "equalize", "gains": {"*": {"A": 1.5}}}],
        "rectify": {"enabled": rectify},
    }
    path = tmp_path / "torso.json"
    path.write_text(json.dumps(recipe))
    return path


def test_rectify_without_legs_names_the_recipe_and_the_key(tmp_path):
    result = _eqapp("apply", _no_legs_recipe(tmp_path, True), "-o", tmp_path / "o.bvh")
    assert result.returncode == 2, result.stderr
    line = result.stderr.strip()
    assert "\n" not in line and "Traceback" not in line
    assert line.startswith(f"eqapp: error: {tmp_path / 'torso.json'}: rectify: no feet found")
    assert not (tmp_path / "o.bvh").exists()


def test_an_edit_without_legs_still_runs(tmp_path):
    result = _eqapp("apply", _no_legs_recipe(tmp_path, False), "-o", tmp_path / "o.bvh")
    assert result.returncode == 0, result.stderr
    assert load_bvh(tmp_path / "o.bvh").n_frames == 3


def test_apply_missing_recipe(tmp_path):
    result = _eqapp("apply", tmp_path / "nope.json", "-o", tmp_path / "o.bvh")
    assert result.returncode == 2
    assert "nope.json" in result.stderr and len(result.stderr.strip().splitlines()) == 1
