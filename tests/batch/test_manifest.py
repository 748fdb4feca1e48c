"""The manifest decides what --resume skips: only outputs whose input, recipe and own bytes
are unchanged."""

from __future__ import annotations

from eqapp.batch.manifest import MANIFEST_NAME, Manifest, recipe_hash, sha256


def _written(tmp_path, rel="a/x.bvh", data=b"out"):
    (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
    (tmp_path / rel).write_bytes(data)
    m = Manifest(tmp_path)
    m.record(rel, "in1", "r1", sha256(data))
    return Manifest(tmp_path)  # read back from disk


def test_an_entry_matches_only_the_same_input_recipe_and_output(tmp_path):
    m = _written(tmp_path)
    assert m.up_to_date("a/x.bvh", "in1", "r1")
    assert not m.up_to_date("a/x.bvh", "in2", "r1")
    assert not m.up_to_date("a/x.bvh", "in1", "r2")
    assert not m.up_to_date("a/other.bvh", "in1", "r1")
    (tmp_path / "a" / "x.bvh").write_bytes(b"edited by hand")
    assert not m.up_to_date("a/x.bvh", "in1", "r1")
    (tmp_path / "a" / "x.bvh").unlink()
    assert not m.up_to_date("a/x.bvh", "in1", "r1")


def test_a_line_cut_short_by_a_crash_is_ignored(tmp_path):
    _written(tmp_path)
    with open(tmp_path / MANIFEST_NAME, "a") as fh:
        fh.write('{"output": "a/y.bvh", "input_sha')
    m = Manifest(tmp_path)
    assert m.up_to_date("a/x.bvh", "in1", "r1")
    assert set(m.entries) == {"a/x.bvh"}


def test_the_recipe_hash_ignores_the_base_and_paths_but_not_contents_or_edits():
    recipe = {
        "eqapp_recipe": 1,
        "sources": {"b": {"path": "/one/base.bvh"}, "t": {"path": "/one/t.bvh"}},
        "base": "b",
        "operations": [{"op": "equalize", "gains": {"*": {"A": 1.5}}}],
    }
    h = recipe_hash(recipe, "b", {"b": "base1", "t": "tex1"}, "0.1")
    moved = {**recipe, "sources": {"b": {"path": "/x.bvh"}, "t": {"path": "/two/t.bvh"}}}
    assert recipe_hash(moved, "b", {"b": "base2", "t": "tex1"}, "0.1") == h
    assert recipe_hash(recipe, "b", {"b": "base1", "t": "tex2"}, "0.1") != h
    assert recipe_hash(recipe, "b", {"b": "base1", "t": "tex1"}, "0.2") != h
    louder = {**recipe, "operations": [{"op": "equalize", "gains": {"*": {"A": 2.0}}}]}
    assert recipe_hash(louder, "b", {"b": "base1", "t": "tex1"}, "0.1") != h
