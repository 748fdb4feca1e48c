"""Hostile BVH files (issue 13): each is refused with one clear line and its line number, or
read correctly; never a RecursionError, MemoryError, hang or numpy warning."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest

import eqapp
from eqapp.core.motion import bvh
from eqapp.core.motion.bvh import format_bvh, load_bvh, parse_bvh

FRAME2 = "4 5 6 10 20 30 40 50 60"


def bvh_error(data) -> eqapp.BVHError:
    with pytest.raises(eqapp.BVHError) as info:
        parse_bvh(data)
    return info.value


def _chain(depth: int, channels: str = "CHANNELS 3 Zrotation Yrotation Xrotation") -> str:
    lines = ["HIERARCHY", "ROOT J0", "{", "OFFSET 0 0 0", channels]
    for k in range(1, depth):
        lines += [f"JOINT J{k}", "{", "OFFSET 0 1 0", channels]
    lines += ["End Site", "{", "OFFSET 0 1 0", "}"] + ["}"] * depth
    lines += ["MOTION", "Frames: 1", "Frame Time: 0.04", " ".join(["0"] * 3 * depth)]
    return "\n".join(lines) + "\n"


def test_5000_deep_nesting_is_a_bvh_error_with_its_line():
    e = bvh_error(_chain(5000))
    assert "nested deeper than 256" in str(e)
    assert e.line == 2 + 4 * 256  # J256, the 257th level: J_k is on line 2 + 4k


def test_200_deep_nesting_reads_and_writes_back():
    motion = parse_bvh(_chain(200))
    assert motion.skeleton.n_joints == 200
    assert list(motion.skeleton.parents) == [-1, *range(199)]
    again = parse_bvh(format_bvh(motion))
    assert np.array_equal(again.skeleton.parents, motion.skeleton.parents)


@pytest.mark.parametrize("frame_time", ["5e-324", "1e-9", "0.00001", "11", "1e300"])
def test_a_frame_time_out_of_range_is_refused_by_line(tiny_text, frame_time):
    e = bvh_error(tiny_text.replace("Frame Time: 0.04", f"Frame Time: {frame_time}"))
    assert e.line == 18 and "fps" in str(e)


@pytest.mark.parametrize("frame_time", ["0.0001", "10", "0.0083333"])
def test_frame_times_at_the_range_ends_read(tiny_text, frame_time):
    motion = parse_bvh(tiny_text.replace("Frame Time: 0.04", f"Frame Time: {frame_time}"))
    assert np.isfinite(motion.fps) and motion.frame_time == float(frame_time)


def _zero_channel_clip(frames: str) -> str:
    return (
        "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 0\n  End Site\n  {\n"
        "    OFFSET 0 1 0\n  }\n}\nMOTION\nFrames: 2\nFrame Time: 0.04\n" + frames
    )


def test_channels_0_with_text_as_frames_is_refused():
    e = bvh_error(_zero_channel_clip("\nhello world\n"))
    assert e.line == 15 and "expected 0 values" in str(e)


def test_channels_0_with_blank_frames_reads():
    motion = parse_bvh(_zero_channel_clip("\n\n"))
    assert motion.channels.shape == (2, 0)


@pytest.mark.parametrize(
    ("old", "new", "line"),
    [
        ("OFFSET 0 10 0", "OFFSET 0 \uff11\uff10 0", 8),  # full-width digits
        ("OFFSET 0 10 0", "OFFSET 0 1_0 0", 8),
        ("Frames: 2", "Frames: \uff12", 17),
        ("Frames: 2", "Frames: 0_2", 17),
        ("Frame Time: 0.04", "Frame Time: 0.0_4", 18),
        ("CHANNELS 3 Z", "CHANNELS \uff13 Z", 9),
        (FRAME2, "4 5 6 1_0 20 30 40 50 60", 20),
        (FRAME2, "4 5 6 \uff11\uff10 20 30 40 50 60", 20),
    ],
)
def test_numbers_python_accepts_but_bvh_does_not_are_refused(tiny_text, old, new, line):
    assert old in tiny_text
    e = bvh_error(tiny_text.replace(old, new))
    assert e.line == line


@pytest.mark.parametrize(
    ("old", "new", "line"),
    [
        ("OFFSET 0 10 0", "OFFSET 0 1e308 0", 8),
        ("OFFSET 0 10 0", "OFFSET 0 -3e12 0", 8),
        (FRAME2, "4 1e308 6 10 20 30 40 50 60", 20),
        (FRAME2, "4 5 6 10 20 30 40 50 -1e300", 20),
    ],
)
def test_absurd_magnitudes_are_refused(tiny_text, old, new, line):
    e = bvh_error(tiny_text.replace(old, new))
    assert e.line == line and "beyond" in str(e)


def test_1e308_values_give_no_numpy_warning(tiny_text):
    # pytest runs with filterwarnings=error: an overflow warning anywhere fails this test.
    with pytest.raises(eqapp.BVHError):
        parse_bvh(tiny_text.replace(FRAME2, " ".join(["1e308"] * 9)))


def test_cr_only_line_ends_read_like_lf(tiny_text):
    lf = parse_bvh(tiny_text)
    cr = parse_bvh(tiny_text.replace("\n", "\r"))
    assert np.array_equal(cr.channels, lf.channels)
    assert cr.skeleton.names == lf.skeleton.names
    assert any("CR-only" in w for w in cr.warnings)


def test_cr_only_errors_keep_their_line(tiny_text):
    e = bvh_error(tiny_text.replace(FRAME2, "4 5 6").replace("\n", "\r"))
    assert e.line == 20


@pytest.mark.parametrize("name", ["/dev/zero", "/dev/urandom", "/dev/null"])
def test_devices_are_refused_before_reading(name):
    with pytest.raises(eqapp.BVHError) as info:
        load_bvh(name)
    assert str(info.value) == f"{name}: this is a device or socket, not a regular file; refused"


def test_a_fifo_is_refused_without_waiting(tmp_path):
    fifo = tmp_path / "clip.bvh"
    os.mkfifo(fifo)
    start = time.monotonic()
    with pytest.raises(eqapp.BVHError, match="FIFO"):
        load_bvh(fifo)
    assert time.monotonic() - start < 5


def test_a_folder_is_refused(tmp_path):
    with pytest.raises(eqapp.BVHError, match="folder"):
        load_bvh(tmp_path)


def test_a_file_over_the_size_cap_is_refused(tiny_text, write_bvh, monkeypatch):
    path = write_bvh(tiny_text)
    monkeypatch.setattr(bvh, "MAX_FILE_BYTES", 100)
    with pytest.raises(eqapp.BVHError, match="larger than"):
        load_bvh(path)


def test_a_nul_in_the_name_is_a_bvh_error():
    with pytest.raises(eqapp.BVHError, match="cannot read"):
        load_bvh(Path("clip\x00.bvh"))
