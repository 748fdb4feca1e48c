"""`eqapp apply` on a recipe whose source changed since it was saved: one warning line."""

import json
import shutil

from eqapp.cli import main
from eqapp.core.document.sources import stamp_dict, stamp_file
from eqapp.resources import sample_clip


def test_apply_warns_in_one_line_when_a_source_changed(tmp_path, capsys):
    clip = tmp_path / "walk.bvh"
    shutil.copy(sample_clip(), clip)
    spec = {"path": "walk.bvh", **stamp_dict(stamp_file(clip))}
    recipe = tmp_path / "edit.json"
    recipe.write_text(json.dumps({"eqapp_recipe": 1, "sources": {"w": spec}, "base": "w"}))
    assert main(["apply", str(recipe), "-o", str(tmp_path / "a.bvh")]) == 0
    assert capsys.readouterr().err == ""
    clip.write_bytes(clip.read_bytes().replace(b"Time: .0083333", b"Time: .0083334", 1))
    assert main(["apply", str(recipe), "-o", str(tmp_path / "b.bvh")]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert (
        err.startswith("eqapp: warning: ") and "walk.bvh changed since the recipe was saved" in err
    )
