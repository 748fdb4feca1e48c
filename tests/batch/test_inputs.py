"""Input discovery, the mirrored output tree, and never writing over an input."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from eqapp.batch.inputs import check_no_overwrite, discover


def _tree(root: Path, rels: list[str]) -> None:
    for rel in rels:
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text("x")


def _rels(clips) -> list[str]:
    return [c.rel.as_posix() for c in clips]


def test_a_folder_is_searched_recursively_and_mirrored(tmp_path):
    _tree(tmp_path / "lib", ["a.bvh", "x/b.BVH", "x/y/c.bvh", "x/notes.txt"])
    clips = discover([tmp_path / "lib"], tmp_path / "out")
    assert _rels(clips) == ["a.bvh", "x/b.BVH", "x/y/c.bvh"]
    assert clips[2].output(tmp_path / "out") == tmp_path / "out" / "x" / "y" / "c.bvh"


def test_files_folders_and_globs_together_keep_each_clip_once(tmp_path, monkeypatch):
    _tree(tmp_path, ["lib/a/1.bvh", "lib/a/2.bvh", "lib/b/3.bvh", "lib/b/deep/4.bvh"])
    monkeypatch.chdir(tmp_path)
    clips = discover(["lib/a/1.bvh", "lib/a", "lib/b/**/*.bvh"], tmp_path / "out")
    # relative to the inputs' common folder (lib), so two folders cannot collide
    assert _rels(clips) == ["a/1.bvh", "a/2.bvh", "b/3.bvh", "b/deep/4.bvh"]


def test_outputs_of_an_earlier_batch_inside_the_input_folder_are_not_inputs(tmp_path):
    _tree(tmp_path, ["lib/a.bvh", "lib/out/a.bvh"])
    assert _rels(discover([tmp_path / "lib"], tmp_path / "lib" / "out")) == ["a.bvh"]


@pytest.mark.parametrize("item", ["missing.bvh", "nothing/*.bvh"])
def test_an_input_that_matches_nothing_is_named(tmp_path, monkeypatch, item):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match=item.replace("*", r"\*")):
        discover([item], tmp_path / "out")


def test_a_folder_without_clips_is_an_error(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match=r"no \.bvh clips"):
        discover([tmp_path / "empty"], tmp_path / "out")


def test_the_output_folder_being_the_input_folder_is_refused(tmp_path):
    _tree(tmp_path, ["lib/a.bvh"])
    clips = discover([tmp_path / "lib"], tmp_path / "elsewhere")
    with pytest.raises(ValueError, match="overwrite the input"):
        check_no_overwrite(clips, tmp_path / "lib", [])


@pytest.mark.parametrize("link", ["symlink", "hardlink"])
def test_an_output_linked_to_an_input_is_refused(tmp_path, link):
    _tree(tmp_path, ["lib/a.bvh"])
    clips = discover([tmp_path / "lib"], tmp_path / "out")
    (tmp_path / "out").mkdir()
    make = os.symlink if link == "symlink" else os.link
    make(tmp_path / "lib" / "a.bvh", tmp_path / "out" / "a.bvh")
    with pytest.raises(ValueError, match=r"out/a.bvh: the output would overwrite the input"):
        check_no_overwrite(clips, tmp_path / "out", [])


def test_an_output_over_a_recipe_source_is_refused(tmp_path):
    _tree(tmp_path, ["lib/a.bvh", "out/a.bvh"])
    clips = discover([tmp_path / "lib"], tmp_path / "out")
    check_no_overwrite(clips, tmp_path / "out", [])  # an old output may be replaced
    with pytest.raises(ValueError, match="overwrite the input"):
        check_no_overwrite(clips, tmp_path / "out", [tmp_path / "out" / "a.bvh"])
