"""A small library of short real clips in a folder tree, a recipe for it (texture source
included), and a LocalCluster of two worker processes on 127.0.0.1 shared by the module
tests that need one."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from eqapp.core.motion.bvh import load_bvh, save_bvh
from tests.conftest import CLIP_DIR

FRAMES = 120
#: where each short clip goes in the library tree → the real clip it is cut from
LIBRARY = {
    "cmu/walk.bvh": "cmu_02_01_walk",
    "cmu/jumps/forward.bvh": "cmu_01_01_playground_forward_jumps",
    "cmu/mj_scaled_m.bvh": "cmu_131_01_mj_start_walk_stop_scaled_m",
    "neuron/idle.bvh": "perception_neuron_milad_idle",
    "optitrack/louise.bvh": "optitrack_arena_louise_long",
}


def cut(name: str, path: Path, frames: int = FRAMES) -> Path:
    """The first ``frames`` frames of the real clip ``name``, saved at ``path``."""
    m = load_bvh(CLIP_DIR / f"{name}.bvh")
    path.parent.mkdir(parents=True, exist_ok=True)
    save_bvh(m.with_channels(m.channels[:frames]), path)
    return path


def recipe_for(base: Path, texture: Path, rectify: bool = False) -> dict:
    """Equalize every joint and texture the hips from ``texture``; any rig with Hips."""
    return {
        "eqapp_recipe": 1,
        "sources": {"base": {"path": str(base)}, "style": {"path": str(texture)}},
        "base": "base",
        "decomposition": {"wavelet": "db4", "transform": "swt", "levels": 3},
        "operations": [
            {"op": "equalize", "gains": {"*": {"D1": 1.5, "A": 1.1}}},
            {"op": "texture", "texture": "style", "joints": ["Hips"], "weights": {"D1": 1.0}},
        ],
        "rectify": {"enabled": rectify},
    }


@pytest.fixture(scope="session")
def library(tmp_path_factory) -> Path:
    """A folder tree of five short real clips from three rigs (and two CMU units)."""
    root = tmp_path_factory.mktemp("library")
    for rel, name in LIBRARY.items():
        cut(name, root / rel)
    return root


@pytest.fixture(scope="session")
def recipe_file(tmp_path_factory) -> Path:
    """A recipe whose base and texture are short clips outside the library."""
    folder = tmp_path_factory.mktemp("recipe")
    base = cut("cmu_131_02_mj_start_walk_stop", folder / "base.bvh")
    style = cut("cmu_unidentified_jog", folder / "style.bvh")
    path = folder / "recipe.json"
    path.write_text(json.dumps(recipe_for(base, style)))
    return path


@pytest.fixture(scope="module")
def client():
    """A distributed Client of a LocalCluster: 2 worker processes on 127.0.0.1."""
    from distributed import Client, LocalCluster

    from eqapp.batch.runner import LOCAL_ANY_PORT
    from eqapp.core.threads import SINGLE_THREAD_ENV

    with (
        LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=LOCAL_ANY_PORT,
            env=SINGLE_THREAD_ENV,
        ) as cluster,
        Client(cluster) as c,
    ):
        yield c
