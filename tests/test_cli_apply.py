import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from eqapp.core.motion.bvh import load_bvh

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
    assert "operations[0].gains.LeftUpLeg.Z: unknown band 'Z'" in lines[0]
    assert not out.exists()


def test_apply_missing_recipe(tmp_path):
    result = _eqapp("apply", tmp_path / "nope.json", "-o", tmp_path / "o.bvh")
    assert result.returncode == 2
    assert "nope.json" in result.stderr and len(result.stderr.strip().splitlines()) == 1
