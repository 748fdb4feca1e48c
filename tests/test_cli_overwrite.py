"""The CLI never writes over its inputs without --force (issue 13): the same path, a symbolic
link to it or a hard link of it; and its errors name the user's path, never a temp file."""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from eqapp.cli import main

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "resources" / "clips" / "sample_walk.bvh"
DATA = REPO / "tests" / "data"


@pytest.fixture
def inputs(tmp_path):
    """A recipe texturing the sample walk with a jog, both copied beside it."""
    shutil.copy(SAMPLE, tmp_path / "walk.bvh")
    shutil.copy(DATA / "cmu_unidentified_jog.bvh", tmp_path / "jog.bvh")
    recipe = {
        "eqapp_recipe": 1,
        "sources": {"walk": {"path": "walk.bvh"}, "jog": {"path": "jog.bvh"}},
        "base": "walk",
        "operations": [{"op": "equalize", "gains": {"*": {"A": 1.2}}}],
    }
    (tmp_path / "r.json").write_text(json.dumps(recipe))
    return tmp_path


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


def _refused(capsys, argv, output) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith(f"eqapp: error: {output}: this is ") and "--force" in err[0]
    return err[0]


@pytest.mark.parametrize(
    ("output", "what"),
    [
        ("walk.bvh", "the source"),
        ("jog.bvh", "the source"),  # a source the edit does not even use
        ("r.json", "the recipe"),
        ("link-to-walk.bvh", "the source"),
        ("link-to-recipe.json", "the recipe"),
        ("hard-walk.bvh", "the source"),
        ("sub/../walk.bvh", "the source"),
    ],
)
def test_apply_refuses_to_write_over_an_input(inputs, capsys, output, what):
    (inputs / "link-to-walk.bvh").symlink_to(inputs / "walk.bvh")
    (inputs / "link-to-recipe.json").symlink_to(inputs / "r.json")
    os.link(inputs / "walk.bvh", inputs / "hard-walk.bvh")
    (inputs / "sub").mkdir()
    before = _snapshot(inputs)
    out = inputs / output
    line = _refused(capsys, ["apply", str(inputs / "r.json"), "-o", str(out)], out)
    assert what in line
    assert _snapshot(inputs) == before


def test_apply_with_force_writes_over_the_source(inputs, capsys):
    walk = inputs / "walk.bvh"
    before = walk.read_bytes()
    assert main(["apply", str(inputs / "r.json"), "-o", str(walk), "--force"]) == 0
    assert walk.read_bytes() != before


def test_apply_into_a_missing_folder_names_the_output(inputs, capsys):
    out = inputs / "no" / "out.bvh"
    assert main(["apply", str(inputs / "r.json"), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"eqapp: error: {out}: cannot write the file: No such file")
    assert "tmp" not in err.replace(str(inputs), "")


@pytest.mark.parametrize("output", ["walk.bvh", "r.json", "jog.bvh"])
def test_render_refuses_to_write_over_an_input(inputs, capsys, output):
    before = _snapshot(inputs)
    out = inputs / output
    argv = ["render", str(inputs / "walk.bvh"), "--recipe", str(inputs / "r.json")]
    _refused(capsys, [*argv, "-o", str(out)], out)
    assert _snapshot(inputs) == before


def test_render_writes_an_ordinary_file_mode(tmp_path):
    out = tmp_path / "f.png"
    script = (
        "import os, sys; os.umask(0o022); from eqapp.cli import main; "
        f"sys.exit(main(['render', {str(SAMPLE)!r}, '-o', {str(out)!r}, '--size', '64x48']))"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert stat.S_IMODE(out.stat().st_mode) == 0o644  # 0600 before
