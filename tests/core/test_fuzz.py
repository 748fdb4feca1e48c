"""Seeded mutational fuzzing of the BVH reader and the recipe validator (issue 13).

Every mutated BVH file must parse or raise BVHError (a ValueError); every mutated recipe must
load or raise RecipeError. Nothing else: no TypeError, RecursionError, MemoryError, overflow,
numpy warning (pytest turns warnings into errors) or hang. The clips of tests/data are cut to a
few frames first so a case takes about a millisecond.

A few thousand cases run in the suite; set EQAPP_FUZZ_CASES (BVH cases; recipes get a tenth)
for a longer run, and EQAPP_FUZZ_SEED to try other seeds.
"""

from __future__ import annotations

import copy
import json
import math
import os
import random
import re
import reprlib
import time
from pathlib import Path

import numpy as np
import pytest

from eqapp.core.document.recipe import RecipeError, load_recipe, run_recipe
from eqapp.core.motion.bvh import BVHError, parse_bvh

DATA = Path(__file__).resolve().parents[1] / "data"
CASES = int(os.environ.get("EQAPP_FUZZ_CASES", "3000"))
SEED = int(os.environ.get("EQAPP_FUZZ_SEED", "13"))
#: A generous bound that only a hang or a runaway allocation can exceed; not a speed test.
CASE_SECONDS = 5.0
FRAMES_KEPT = 4

HOSTILE_NUMBERS = [
    "1e308",
    "-1e308",
    "1e309",
    "nan",
    "-inf",
    "Infinity",
    "5e-324",
    "0",
    "-0",
    "1_0",
    "\uff11\uff12",
    "0x10",
    "1e",
    ".",
    "-",
    "+.e1",
    "99999999999999999999999",
    "9" * 400,
    "1,5",
    "١٢",
    "1.2.3",
    "0.0001",
    "10",
    "-1",
    "3e12",
    "\u00a01",
]
INSERTS = [
    "{",
    "}",
    "{ {",
    "} }",
    "ROOT",
    "JOINT",
    "JOINT X",
    "End Site",
    "End",
    "Site",
    "MOTION",
    "HIERARCHY",
    "CHANNELS",
    "CHANNELS 0",
    "CHANNELS 7",
    "CHANNELS 3 Xrotation",
    "OFFSET",
    "OFFSET 1 2",
    "Frames:",
    "Frames: 0",
    "Frames: 999999999",
    "Frame Time: 0",
    "Frame Time: 1e-300",
    "\x00",
    "\r",
    "\r\n",
    "\t",
    "\ufeff",
    "Xposition",
    "\n\n\n",
]


def _cut(text: str, frames: int = FRAMES_KEPT) -> str:
    """The clip with its first ``frames`` frames only (the header says so)."""
    lines = text.splitlines(keepends=True)
    at = next(i for i, line in enumerate(lines) if line.strip().startswith("Frame Time"))
    head = re.sub(r"Frames:\s*\d+", f"Frames: {frames}", "".join(lines[: at + 1]))
    return head + "".join(lines[at + 1 : at + 1 + frames])


def _seeds() -> list[str]:
    return [_cut(p.read_text(encoding="utf-8")) for p in sorted(DATA.glob("*.bvh"))]


def _byte_flip(rng, data: bytes) -> bytes:
    i = rng.randrange(len(data))
    return data[:i] + bytes([rng.randrange(256)]) + data[i + 1 :]


def _truncate(rng, data: bytes) -> bytes:
    return data[: rng.randrange(len(data))]


def _lines_op(rng, data: bytes) -> bytes:
    lines = data.split(b"\n")
    i = rng.randrange(len(lines))
    if rng.random() < 0.5:
        lines.insert(i, lines[rng.randrange(len(lines))])  # duplicate a line
    else:
        del lines[i]
    return b"\n".join(lines)


_WORD = re.compile(rb"\S+")
_NUMBER = re.compile(rb"-?\d+(?:\.\d+)?(?:e-?\d+)?")


def _span_near(rng, data: bytes, pattern: re.Pattern) -> tuple[int, int] | None:
    """The first match at or after a random position (or from the start)."""
    match = pattern.search(data, rng.randrange(len(data))) or pattern.search(data)
    return match.span() if match else None


def _token_swap(rng, data: bytes) -> bytes:
    a, b = sorted((_span_near(rng, data, _WORD) or (0, 0), _span_near(rng, data, _WORD) or (0, 0)))
    if a[1] > b[0]:
        return data
    return data[: a[0]] + data[b[0] : b[1]] + data[a[1] : b[0]] + data[a[0] : a[1]] + data[b[1] :]


def _number(rng, data: bytes) -> bytes:
    span = _span_near(rng, data, _NUMBER)
    if span is None:
        return data
    return data[: span[0]] + rng.choice(HOSTILE_NUMBERS).encode() + data[span[1] :]


def _insert(rng, data: bytes) -> bytes:
    at = _span_near(rng, data, re.compile(rb"\s"))
    at = at[0] if at else 0
    return data[:at] + b" " + rng.choice(INSERTS).encode() + b" " + data[at:]


MUTATIONS = [_byte_flip, _truncate, _lines_op, _token_swap, _number, _number, _insert, _insert]


def _mutate(rng, text: str) -> bytes:
    data = text.encode("utf-8")
    for _ in range(rng.choice((1, 1, 2, 3))):
        if not data:
            break
        data = rng.choice(MUTATIONS)(rng, data)
    return data


def _check_bvh_case(data: bytes) -> str:
    start = time.perf_counter()
    try:
        motion = parse_bvh(data)
    except BVHError:
        outcome = "refused"
    else:
        assert np.isfinite(motion.channels).all() and math.isfinite(motion.fps)
        outcome = "read"
    assert time.perf_counter() - start < CASE_SECONDS
    return outcome


def test_fuzz_bvh_reader():
    rng = random.Random(SEED)
    seeds = _seeds()
    outcomes = {"read": 0, "refused": 0}
    for case in range(CASES):
        data = _mutate(rng, rng.choice(seeds))
        try:
            outcomes[_check_bvh_case(data)] += 1
        except Exception as exc:  # report the case so it can be replayed
            raise AssertionError(f"case {case} (seed {SEED}): {exc!r}\n{data[:3000]!r}") from exc
    print(f"BVH fuzz: {CASES} cases, {outcomes}, failures: 0")
    assert outcomes["read"] > 0 and outcomes["refused"] > 0  # both paths were exercised


# -- recipes --------------------------------------------------------------------------------

HOSTILE_VALUES = [
    None,
    True,
    False,
    0,
    -1,
    1.5,
    1e308,
    -1e308,
    10**400,
    "",
    "x" * 5000,
    "db38",
    "auto",
    [],
    [1, 2],
    [[0, 0], [1e308, 1e308]],
    {},
    {"A": 1},
    {"pairs": []},
    [None],
    ["walk"],
    {"": None},
    "../" * 50,
    "walk",
    "jog",
    "*",
    "A",
    "D1",
    [0.5, 0.5],
]


def _deep(depth: int = 10_000):
    value: list = []
    for _ in range(depth):
        value = [value]
    return value


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fuzz")
    for name in ("cmu_02_01_walk", "cmu_unidentified_jog"):
        text = (DATA / f"{name}.bvh").read_text(encoding="utf-8")
        (folder / f"{name.split('_')[-1]}.bvh").write_text(_cut(text, 48))
    return folder


BASE_RECIPE = {
    "eqapp_recipe": 1,
    "sources": {"walk": {"path": "walk.bvh"}, "jog": {"path": "jog.bvh"}},
    "base": "walk",
    "decomposition": {"wavelet": "db2", "transform": "swt", "levels": 2, "rotations": "rotvec"},
    "operations": [
        {"op": "equalize", "gains": {"LeftUpLeg": {"A": 1.5}, "*": {"D1": 0.5}}},
        {
            "op": "texture",
            "texture": "jog",
            "joints": ["Hips"],
            "weights": {"D1": 1},
            "warp": [[0, 0], [40, 30]],
        },
        {"op": "blend", "clips": ["walk", "jog"], "weights": {"A": [0.5, 0.5]}, "warp": None},
    ],
    "rectify": {"enabled": False, "contacts": "auto"},
}


def _paths(obj, prefix=()):
    yield prefix
    if len(prefix) > 8:  # not into a deep list an earlier mutation put there
        return
    if isinstance(obj, dict):
        for key, value in obj.items():
            yield from _paths(value, (*prefix, key))
    elif isinstance(obj, list):
        for i, value in enumerate(obj):
            yield from _paths(value, (*prefix, i))


def _mutate_recipe(rng, recipe: dict) -> dict:
    recipe = copy.deepcopy(recipe)
    for _ in range(rng.choice((1, 1, 2))):
        path = rng.choice([p for p in _paths(recipe) if p])
        parent = recipe
        for key in path[:-1]:
            parent = parent[key]
        last, roll = path[-1], rng.random()
        if roll < 0.15 and isinstance(parent, dict):
            del parent[last]
        elif roll < 0.25 and isinstance(parent, dict):
            parent[rng.choice(["extra", "", "op", "gains", "1", "size", "sha256"])] = rng.choice(
                HOSTILE_VALUES
            )
        elif roll < 0.3:
            parent[last] = _deep()
        else:
            parent[last] = copy.deepcopy(rng.choice(HOSTILE_VALUES))
    return recipe


def _check_recipe_case(recipe, folder: Path, run: bool) -> str:
    start = time.perf_counter()
    try:
        if run:
            run_recipe(recipe, base_dir=folder)
        else:
            path = folder / "case.json"
            try:
                path.write_text(json.dumps(recipe))
            except (ValueError, RecursionError):  # not expressible as JSON: the API path
                run_recipe(recipe, base_dir=folder)
                return "ran"
            load_recipe(path)
    except RecipeError:
        outcome = "refused"
    else:
        outcome = "ran" if run else "loaded"
    assert time.perf_counter() - start < CASE_SECONDS * 4
    return outcome


def test_fuzz_recipes(fuzz_dir):
    rng = random.Random(SEED)
    assert run_recipe(BASE_RECIPE, base_dir=fuzz_dir).n_frames == 48
    outcomes = {"loaded": 0, "ran": 0, "refused": 0}
    cases = max(CASES // 10, 1)
    for case in range(cases):
        recipe = _mutate_recipe(rng, BASE_RECIPE)
        try:
            outcomes[_check_recipe_case(recipe, fuzz_dir, run=case % 8 == 0)] += 1
        except Exception as exc:
            shown = reprlib.repr(recipe)  # depth-limited: a case may hold a 10,000-deep list
            raise AssertionError(f"case {case} (seed {SEED}): {exc!r}\n{shown}") from exc
    print(f"recipe fuzz: {cases} cases, {outcomes}, failures: 0")
    assert outcomes["refused"] > 0 and outcomes["loaded"] + outcomes["ran"] > 0
