"""Shared fixtures: the real clips in tests/data and small synthetic BVH files."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


#: The free clips the tests use (origin and licence in tests/data/SOURCES.md).
CLIP_DIR = REPO / "tests" / "data"


#: name → (joints, end sites, frames, channels, frame time, rotation orders) per SOURCES.md
CLIPS = {
    "cmu_01_01_playground_forward_jumps": (31, 7, 2752, 96, 0.0083333, {"ZYX"}),
    "cmu_01_14_playground_climb_jump_down": (31, 7, 2339, 96, 0.0083333, {"ZYX"}),
    "cmu_02_01_walk": (31, 7, 344, 96, 0.0083333, {"ZYX"}),
    "cmu_131_01_mj_start_walk_stop": (31, 7, 994, 96, 0.0083333, {"ZYX", "ZXY"}),
    "cmu_131_01_mj_start_walk_stop_scaled_m": (31, 7, 995, 96, 0.008333, {"ZYX", "ZXY"}),
    "cmu_131_02_mj_start_walk_stop": (31, 7, 1247, 96, 0.0083333, {"ZYX", "ZXY"}),
    "cmu_131_03_mj_start_hop_stop": (31, 7, 1102, 96, 0.0083333, {"ZYX", "ZXY"}),
    "cmu_unidentified_jog": (31, 7, 278, 96, 0.0083333, {"ZYX"}),
    "optitrack_arena_louise_long": (18, 5, 2998, 57, 0.01, {"ZXY"}),
    "perception_neuron_milad_idle": (59, 13, 422, 354, 0.008, {"XYZ"}),
}


@pytest.fixture(scope="session")
def clip_dir() -> Path:
    return CLIP_DIR


@pytest.fixture
def clip(clip_dir):
    """clip(name) → the path of a real clip in tests/data."""

    def get(name: str) -> Path:
        path = clip_dir / f"{name}.bvh"
        assert path.is_file(), f"{path} is missing: the test clips belong in the repository"
        return path

    return get


@pytest.fixture
def write_bvh(tmp_path):
    """write_bvh(text_or_bytes, name="clip.bvh") → path of the file written in tmp_path."""

    def write(content: str | bytes, name: str = "clip.bvh") -> Path:
        path = tmp_path / name
        path.write_bytes(content.encode("utf-8") if isinstance(content, str) else content)
        return path

    return write


def pytest_generate_tests(metafunc):
    # A test taking `clip_name` runs once per real clip.
    if "clip_name" in metafunc.fixturenames:
        metafunc.parametrize("clip_name", list(CLIPS), ids=list(CLIPS))


@pytest.fixture
def clip_path(clip, clip_name) -> Path:
    return clip(clip_name)


@pytest.fixture
def clip_spec(clip_name):
    """(joints, end sites, frames, channels, frame time, rotation orders) of the clip."""
    return CLIPS[clip_name]


# -- synthetic files ------------------------------------------------------------------------

#: Two joints, a 6-channel root and a 3-channel child with an End Site; two frames.
TINY = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT Chest
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.04
1 2 3 0 0 0 0 0 0
4 5 6 10 20 30 40 50 60
"""


def tiny_frames(n: int) -> str:
    """TINY (a torso: no legs) with its two frames repeated to ``n`` frames."""
    head, frames = TINY.split("Frame Time: 0.04\n")
    lines = frames.splitlines(keepends=True)
    body = "".join(lines[k % len(lines)] for k in range(n))
    return head.replace("Frames: 2", f"Frames: {n}") + "Frame Time: 0.04\n" + body


@pytest.fixture
def tiny_text() -> str:
    """A small valid BVH file (hierarchy on lines 1-15, MOTION on 16, frames on 19-20)."""
    return TINY
