import copy
import json
import os
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from eqapp.core.document.recipe import RecipeError, load_recipe, run_recipe

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "resources" / "recipes" / "longer_steps.json"


def _recipe(clip_dir):
    return {
        "eqapp_recipe": 1,
        "sources": {
            "walk": {"path": "cmu_02_01_walk.bvh"},
            "jog": {"path": "cmu_unidentified_jog.bvh"},
        },
        "base": "walk",
        "decomposition": {
            "wavelet": "db4",
            "transform": "swt",
            "levels": None,
            "rotations": "rotvec",
        },
        "operations": [
            {
                "op": "equalize",
                "gains": {"LeftUpLeg": {"A": 1.5}, "*": {"D1": 1.0}},
                "root_gains": {"A": 1.0},
            },
            {
                "op": "texture",
                "texture": "jog",
                "joints": ["Hips"],
                "weights": {"D1": 1, "D2": 0.5},
                "warp": "auto",
            },
            {
                "op": "blend",
                "clips": ["walk", "jog"],
                "weights": {"A": [0.5, 0.5], "D1": [0.0, 1.0]},
                "warp": {"pairs": [[0, 0], [200, 160]]},
            },
        ],
        "rectify": {"enabled": False, "contacts": "auto"},
    }


def test_the_example_recipe_runs_and_lengthens_the_steps():
    recipe = load_recipe(EXAMPLE)
    assert Path(recipe["sources"]["walk"]["path"]).is_absolute()
    out = run_recipe(EXAMPLE)
    from eqapp.core.motion.bvh import load_bvh

    walk = load_bvh(REPO / "resources" / "clips" / "sample_walk.bvh")
    col = walk.skeleton.rotation_columns[walk.skeleton.index("LeftLeg")][2]
    ratio = np.ptp(out.channels[1:, col]) / np.ptp(walk.channels[1:, col])
    assert 1.2 < ratio < 1.7


def test_a_full_recipe_runs_from_a_dict(clip_dir):
    out = run_recipe(_recipe(clip_dir), base_dir=clip_dir)
    assert out.n_frames == 344 and out.skeleton.n_joints == 31


def _set(d, path, value):
    *head, last = path
    for key in head:
        d = d[key]
    if value is _DELETE:
        del d[last]
    else:
        d[last] = value


_DELETE = object()

CASES = [
    (
        ("operations", 0, "gains", "LeftUpLeg", "Z"),
        1.0,
        "operations[0].gains.LeftUpLeg.Z: unknown band 'Z'; bands are A, D4..D1",
    ),
    (
        ("operations", 0, "gains", "Tail"),
        {"A": 1},
        "operations[0].gains.Tail: unknown joint 'Tail'",
    ),
    (("operations", 0, "colour"), "red", "operations[0].colour: unknown key 'colour'"),
    (("extra",), 1, "extra: unknown key 'extra'"),
    (("operations", 1, "weights", "D1"), 1.7, "operations[1].weights.D1: weight 1.7 is outside"),
    (("operations", 2, "weights", "A"), [0.7, 0.7], "operations[2].weights.A: weights sum to 1.4"),
    (
        ("operations", 2, "warp", "pairs"),
        [[0, 0], [100, 80], [90, 120]],
        "operations[2].warp.pairs[2]: warp is not monotone",
    ),
    (("sources", "jog", "path"), "missing.bvh", "sources.jog.path: no such file: "),
    (("operations", 1, "texture"), "run", "operations[1].texture: unknown source 'run'"),
    (("operations", 2, "clips", 1), "run", "operations[2].clips[1]: unknown source 'run'"),
    (("operations", 1, "joints", 0), "Tail", "operations[1].joints[0]: unknown joint 'Tail'"),
    (("operations", 0, "op"), "sharpen", "operations[0].op: unknown operation 'sharpen'"),
    (("decomposition", "wavelet"), "db99", "decomposition.wavelet: unknown wavelet 'db99'"),
    (("decomposition", "transform"), "fft", "decomposition.transform: 'fft' is not one of"),
    (("decomposition", "levels"), 0, "decomposition.levels: must be null or a whole number"),
    (("eqapp_recipe",), 2, "eqapp_recipe: unsupported version 2"),
    (("base",), "run", "base: unknown source 'run'"),
    (
        ("operations", 0, "gains", "LeftUpLeg", "A"),
        "big",
        "operations[0].gains.LeftUpLeg.A: must be a finite number",
    ),
    (("rectify", "mode"), "slow", "rectify.mode: 'slow' is not one of fast, optimize"),
    (
        ("rectify", "contacts"),
        [{"foot": "middle", "start": 1, "end": 5}],
        "rectify.contacts[0].foot: 'middle' is not left or right",
    ),
    (
        ("rectify", "contacts"),
        [{"foot": "left", "start": 9, "end": 5}],
        "rectify.contacts[0].end: ends (5) before it starts (9)",
    ),
    (("rectify", "enabled"), "yes", "rectify.enabled: must be true or false"),
    (("rectify", "limits"), "on", "rectify.limits: must be true or false"),
    (("sources",), _DELETE, "sources: missing"),
]


@pytest.mark.parametrize(
    ("path", "value", "message"), CASES, ids=[c[2].split(":")[0] for c in CASES]
)
def test_validation_errors_name_their_key(clip_dir, path, value, message):
    recipe = _recipe(clip_dir)
    _set(recipe, path, value)
    with pytest.raises(RecipeError) as err:
        run_recipe(recipe, base_dir=clip_dir)
    assert str(err.value).startswith(message), str(err.value)


def test_bad_json_names_the_line(tmp_path):
    path = tmp_path / "r.json"
    path.write_text('{"eqapp_recipe": 1,\n "sources": }')
    with pytest.raises(RecipeError, match=r"r.json:2:13: not valid JSON"):
        load_recipe(path)


def _with_rectify(clip_dir, **rect):
    recipe = _recipe(clip_dir)
    recipe["operations"] = recipe["operations"][:1]
    recipe["rectify"] = {"enabled": True, **rect}
    return recipe


def test_rectify_not_in_this_build(clip_dir, monkeypatch):
    monkeypatch.setitem(sys.modules, "eqapp.core.feet.rectify", None)
    with pytest.raises(RecipeError, match="rectify: rectification is not available in this build"):
        run_recipe(_with_rectify(clip_dir), base_dir=clip_dir)


def test_rectify_is_called_with_the_base_as_reference(clip_dir, monkeypatch):
    calls = []
    fake = types.ModuleType("eqapp.core.feet.rectify")

    def rectify(edited, reference=None, contacts=None, mode="fast", limits=True):
        calls.append((edited, reference, contacts, mode, limits))
        return edited

    fake.rectify = rectify
    monkeypatch.setitem(sys.modules, "eqapp.core.feet.rectify", fake)
    contacts = [{"foot": "left", "start": 10, "end": 40}]
    run_recipe(_with_rectify(clip_dir, contacts=contacts, mode="optimize"), base_dir=clip_dir)
    _edited, reference, got, mode, limits = calls[0]
    assert reference.n_frames == 344 and reference.source.endswith("cmu_02_01_walk.bvh")
    assert got.to_list() == contacts and mode == "optimize"  # the list, as a Contacts
    assert limits is True  # joint limits on unless the recipe turns them off
    run_recipe(_with_rectify(clip_dir), base_dir=clip_dir)
    assert calls[1][2] is None and calls[1][3] == "fast"
    run_recipe(_with_rectify(clip_dir, limits=False), base_dir=clip_dir)
    assert calls[2][4] is False


def test_rectify_with_hand_made_contacts_runs_for_real(clip_dir):
    contacts = [
        {"foot": "left", "start": 30, "end": 90},
        {"foot": "right", "start": 100, "end": 160},
    ]
    out = run_recipe(_with_rectify(clip_dir, contacts=contacts), base_dir=clip_dir)
    assert out.n_frames == 344


def test_rectify_contacts_errors_name_the_item(clip_dir):
    bad = [{"foot": "left", "start": 30, "end": 9000}]
    with pytest.raises(RecipeError, match=r"rectify\.contacts"):
        run_recipe(_with_rectify(clip_dir, contacts=bad), base_dir=clip_dir)


def test_recipe_is_not_modified(clip_dir):
    recipe = _recipe(clip_dir)
    before = copy.deepcopy(recipe)
    run_recipe(recipe, base_dir=clip_dir)
    assert recipe == before
    assert json.dumps(recipe)


HOSTILE = [
    (("operations", 0, "gains"), [1, 2], "operations[0].gains: must map joint names"),
    (("operations", 1, "weights"), "D1", "operations[1].weights: must map band names"),
    (("decomposition", "wavelet"), 4, "decomposition.wavelet: must be a wavelet name, got 4"),
    (("decomposition", "transform"), ["swt"], "decomposition.transform: ['swt'] is not one"),
    (("decomposition", "mode"), {}, "decomposition.mode: {} is not one of"),
    (("decomposition", "rotations"), None, "decomposition.rotations: None is not one of"),
    (("decomposition",), None, "decomposition: must be a JSON object"),
    (("operations", 0), None, 'operations[0]: an operation is an object with an "op" key'),
    (("operations", 0, "gains", "LeftUpLeg"), None, "operations[0].gains.LeftUpLeg: must map"),
    (
        ("operations", 0, "gains", "LeftUpLeg", "A"),
        10**400,
        "operations[0].gains.LeftUpLeg.A: must be a finite number, got a huge number",
    ),
    (
        ("operations", 0, "gains", "LeftUpLeg", "A"),
        True,
        "operations[0].gains.LeftUpLeg.A: must be a finite number, got True",
    ),
    (("operations", 2, "weights", "A"), [True, False], "operations[2].weights.A[0]: must be"),
    (("operations", 0, "op"), ["equalize"], "operations[0].op: unknown operation ['equalize']"),
    (("base",), ["walk"], "base: unknown source ['walk']"),
    (("operations", 1, "texture"), {"a": 1}, "operations[1].texture: unknown source {'a': 1}"),
    (("operations", 2, "clips", 0), ["walk"], "operations[2].clips[0]: unknown source"),
    (("sources", "jog", "path"), "x" * 5000, "sources.jog.path: cannot use xxxx"),
    (("sources", "jog", "path"), "a\x00b.bvh", "sources.jog.path: cannot use"),
    (
        ("operations", 2, "warp", "pairs"),
        [[0, 0], [1e308, 1e308]],
        "operations[2].warp.pairs[1]: [1e+308, 1e+308] lies outside the clips "
        "(frames 0..343 and 0..277)",
    ),
    (
        ("operations", 1, "warp"),
        [[0, 0], [343, 300]],
        "operations[1].warp[1]: [343, 300] lies outside the clips (frames 0..343 and 0..277)",
    ),
    (
        ("rectify", "contacts"),
        [{"foot": "left", "start": 10**400, "end": 5}],
        "rectify.contacts[0].start: must be a frame 0..343, got a huge number",
    ),
    (
        ("rectify", "contacts"),
        [{"foot": [], "start": 1, "end": 5}],
        "rectify.contacts[0].foot: [] is not left or right",
    ),
    (
        ("decomposition", "levels"),
        6,
        "decomposition.levels: 6 levels need a longer clip: db4 allows at most 5 on 278 frames",
    ),
]


@pytest.mark.parametrize(
    ("path", "value", "message"), HOSTILE, ids=[c[2].split(":")[0] for c in HOSTILE]
)
def test_wrong_types_and_sizes_are_recipe_errors_naming_the_key(clip_dir, path, value, message):
    recipe = _recipe(clip_dir)
    _set(recipe, path, value)
    with pytest.raises(RecipeError) as err:
        run_recipe(recipe, base_dir=clip_dir)
    assert str(err.value).startswith(message), str(err.value)
    assert len(str(err.value)) < 400


def test_a_long_wavelet_at_many_levels_is_refused_before_any_work(clip_dir):
    """db38 at 12 levels on 344 frames ran for over 120 s."""
    recipe = _recipe(clip_dir)
    recipe["sources"] = {"walk": {"path": "cmu_02_01_walk.bvh"}}
    recipe["operations"] = recipe["operations"][:1]
    recipe["decomposition"].update(wavelet="db38", levels=12)
    with pytest.raises(RecipeError, match=r"decomposition.levels: 12 levels need a longer clip"):
        run_recipe(recipe, base_dir=clip_dir)


def test_the_padding_bound_holds_for_default_levels(clip_dir, monkeypatch):
    from eqapp.core.document import recipe as module

    monkeypatch.setattr(module, "MAX_PADDING", 1000)  # db38 at the default 4 levels pads 1,200
    recipe = _recipe(clip_dir)
    recipe["decomposition"]["wavelet"] = "db38"
    with pytest.raises(RecipeError, match=r"^decomposition: db38 \(76 taps\) at 4 levels"):
        run_recipe(recipe, base_dir=clip_dir)


def test_the_most_levels_the_clips_allow_still_run(clip_dir):
    recipe = _recipe(clip_dir)
    recipe["operations"] = recipe["operations"][:1]
    recipe["decomposition"]["levels"] = 5
    recipe["operations"][0]["gains"] = {"*": {"D5": 1.2}}
    assert run_recipe(recipe, base_dir=clip_dir).n_frames == 344


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[" * 10_000 + "]" * 10_000, "JSON nested too deeply"),
        ('{"eqapp_recipe": ' + "9" * 5000 + "}", "not a readable JSON recipe"),
        (b"\xff\xfe{}", "not UTF-8 text"),
    ],
    ids=["deep", "huge-int", "not-utf8"],
)
def test_hostile_recipe_files(tmp_path, text, message):
    path = tmp_path / "r.json"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    with pytest.raises(RecipeError, match=message) as err:
        load_recipe(path)
    assert str(path) in str(err.value)


def test_a_fifo_or_folder_as_recipe_is_refused_without_waiting(tmp_path):
    fifo = tmp_path / "r.json"
    os.mkfifo(fifo)
    with pytest.raises(RecipeError, match="FIFO"):
        load_recipe(fifo)
    with pytest.raises(RecipeError, match="folder"):
        load_recipe(tmp_path)


def test_a_texture_from_another_rig_names_the_base_clips_joints(clip_dir, tmp_path):
    """The window saves a texture's joints by the base clip's names; a texture clip of another
    rig matches them by role (Xsens's RightUpLeg is MakeHuman's rhip), and the recipe loads."""
    from eqapp.core.motion.bvh import save_bvh
    from tests.zoo.rigs import build_rig

    save_bvh(build_rig("cmu_unidentified_jog", "makehuman_inch").motion, tmp_path / "mh.bvh")
    recipe = _recipe(clip_dir)
    recipe["sources"]["jog"]["path"] = str(tmp_path / "mh.bvh")
    recipe["operations"][1]["joints"] = ["Hips", "LeftUpLeg", "LeftLeg"]
    recipe["operations"][2]["warp"] = None
    out = run_recipe(recipe, base_dir=clip_dir)
    assert out.n_frames == 344
    recipe["operations"][1]["joints"] = ["LeftUpLeg", "LThumb"]  # MakeHuman has no thumbs
    with pytest.raises(RecipeError) as err:
        run_recipe(recipe, base_dir=clip_dir)
    assert str(err.value).startswith(
        "operations[1].joints[1]: the texture clip has no joint matching 'LThumb'"
    )
