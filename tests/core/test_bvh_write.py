"""The writer: load → save → load gives the clip back; the write is atomic."""

from __future__ import annotations

import os

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import eqapp
from eqapp.core.motion.bvh import format_bvh, parse_bvh, save_bvh


def assert_same_clip(a: eqapp.Motion, b: eqapp.Motion) -> None:
    sa, sb = a.skeleton, b.skeleton
    assert sb.names == sa.names
    assert_array_equal(sb.parents, sa.parents)
    assert_allclose(sb.offsets, sa.offsets, rtol=1e-8, atol=1e-12)
    assert sb.channels == sa.channels
    assert sb.rotation_orders == sa.rotation_orders
    assert [s.parent for s in sb.end_sites] == [s.parent for s in sa.end_sites]
    assert_allclose(
        [s.offset for s in sb.end_sites], [s.offset for s in sa.end_sites], rtol=1e-8, atol=1e-12
    )
    assert b.frame_time == pytest.approx(a.frame_time, rel=1e-9)
    assert b.channels.shape == a.channels.shape
    assert_allclose(b.channels, a.channels, rtol=1e-5, atol=1e-9)


def test_round_trip_real_clip(clip_path, tmp_path):
    a = eqapp.load_bvh(clip_path)
    out = tmp_path / "out.bvh"
    save_bvh(a, out)
    b = eqapp.load_bvh(out)
    assert_same_clip(a, b)
    assert b.warnings == ()


SYNTHETIC = {
    "six_channel_child": """HIERARCHY
ROOT mixamorig:Hips
{
\tOFFSET 1.5 -2.25 3e-3
\tCHANNELS 3 Yrotation Xrotation Zrotation
\tJOINT Spine.001
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 6 Zrotation Xposition Yrotation Yposition Zposition Xrotation
\t\tJOINT left-hand
\t\t{
\t\t\tOFFSET 0 5 0
\t\t\tCHANNELS 2 Xrotation Zrotation
\t\t\tEnd Site
\t\t\t{
\t\t\t\tOFFSET 0 2 0
\t\t\t}
\t\t}
\t\tJOINT NoChannels
\t\t{
\t\t\tOFFSET 1 0 0
\t\t\tCHANNELS 0
\t\t}
\t}
}
MOTION
Frames: 3
Frame Time: .0083333
1 2 3 4 5 6 7 8 9 10 11
-0.0000 1.2e-05 -9.2e-007 123456.789 -0.000123456789 1e-300 0 0 0 0 0
179.99999 -179.99999 89.123456789 0.1 0.2 0.3 0.4 0.5 0.6 0.7 0.8
""",
    "two_roots": """HIERARCHY
ROOT A
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation
}
ROOT B
{
  OFFSET 1 0 0
  CHANNELS 3 Zrotation Xrotation Yrotation
  End Site
  {
    OFFSET 0 1 0
  }
}
MOTION
Frames: 1
Frame Time: 0.05
1 2 3 4 5 6 7 8 9
""",
}


@pytest.mark.parametrize("name", list(SYNTHETIC))
def test_round_trip_synthetic(name, tmp_path):
    a = parse_bvh(SYNTHETIC[name])
    out = tmp_path / "out.bvh"
    save_bvh(a, out)
    b = eqapp.load_bvh(out)
    assert_same_clip(a, b)
    assert_allclose(b.global_positions(), a.global_positions(), rtol=1e-6, atol=1e-9)


def test_round_trip_keeps_tiny_and_huge_values(tmp_path):
    a = parse_bvh(SYNTHETIC["six_channel_child"])
    save_bvh(a, tmp_path / "out.bvh")
    b = eqapp.load_bvh(tmp_path / "out.bvh")
    assert b.channels[1, 5] == pytest.approx(1e-300, rel=1e-8)
    assert b.channels[1, 2] == pytest.approx(-9.2e-07, rel=1e-8)
    assert b.channels[1, 3] == pytest.approx(123456.789, rel=1e-8)
    assert b.channels[1, 0] == 0.0


def test_written_text_layout():
    a = parse_bvh(SYNTHETIC["six_channel_child"])
    lines = format_bvh(a).splitlines()
    assert lines[0] == "HIERARCHY"
    assert lines[1] == "ROOT mixamorig:Hips"
    assert lines[3] == "\tOFFSET 1.5 -2.25 0.003"
    assert lines[4] == "\tCHANNELS 3 Yrotation Xrotation Zrotation"
    assert "\t\tCHANNELS 6 Zrotation Xposition Yrotation Yposition Zposition Xrotation" in lines
    assert "\t\t\tCHANNELS 0" in lines
    assert lines.count("\t\t\tEnd Site") == 1
    m = lines.index("MOTION")
    assert lines[m + 1 : m + 3] == ["Frames: 3", "Frame Time: 0.0083333"]
    assert lines[m + 3] == "1 2 3 4 5 6 7 8 9 10 11"
    assert len(lines) == m + 6


def test_write_is_atomic_when_the_rename_fails(tiny_text, tmp_path, monkeypatch):
    target = tmp_path / "clip.bvh"
    target.write_text(tiny_text)
    before = target.read_bytes()
    m = parse_bvh(tiny_text).with_channels(np.zeros((5, 9)))

    def failing_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", failing_replace)
    with pytest.raises(OSError, match="No space left"):
        save_bvh(m, target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.bvh"]


def test_write_is_atomic_when_the_write_fails(tiny_text, tmp_path, monkeypatch):
    target = tmp_path / "clip.bvh"
    target.write_text(tiny_text)
    before = target.read_bytes()

    def failing_fsync(fd):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(os, "fsync", failing_fsync)
    with pytest.raises(OSError, match="Input/output"):
        save_bvh(parse_bvh(tiny_text), target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.bvh"]


def test_write_goes_through_a_temporary_file_in_the_same_folder(tiny_text, tmp_path, monkeypatch):
    calls = []
    real_replace = os.replace

    def spy(src, dst):
        calls.append((os.fspath(src), os.fspath(dst)))
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", spy)
    target = tmp_path / "clip.bvh"
    save_bvh(parse_bvh(tiny_text), target)
    ((src, dst),) = calls
    assert os.path.dirname(src) == str(tmp_path)
    assert src != dst and dst == str(target)
    assert not os.path.exists(src)
    assert eqapp.load_bvh(target).n_frames == 2
    assert oct(target.stat().st_mode & 0o777) == oct(0o644)


def test_overwrite_replaces_the_old_content(tiny_text, tmp_path):
    target = tmp_path / "clip.bvh"
    target.write_text("old")
    a = parse_bvh(tiny_text)
    save_bvh(a, target)
    assert_same_clip(a, eqapp.load_bvh(target))


def _row_by_row(motion: eqapp.Motion) -> str:
    """The writer as it was before it streamed blocks: one %-format per frame, one string."""
    from eqapp.core.motion.bvh import _num, format_hierarchy

    lines = format_hierarchy(motion.skeleton)
    lines += ["MOTION", f"Frames: {motion.n_frames}", f"Frame Time: {_num(motion.frame_time)}"]
    row = " ".join(["%.9g"] * motion.skeleton.n_channels)
    return "\n".join(lines + [row % tuple(r) for r in motion.channels.tolist()]) + "\n"


@pytest.mark.parametrize("n_frames", [0, 1, 2049])
def test_streamed_writer_gives_the_same_bytes_in_any_block_size(clip_path, tmp_path, n_frames):
    from eqapp.core.motion.bvh import iter_bvh, load_bvh

    clip = load_bvh(clip_path)
    rng = np.random.default_rng(n_frames)
    channels = np.resize(clip.channels, (n_frames, clip.skeleton.n_channels))
    if n_frames:  # awkward values too: -0, subnormal, huge, tiny
        channels[0, :4] = [-0.0, 5e-324, 1.234567891e17, -1e-9]
        channels[-1] = rng.normal(0, 1e4, channels.shape[1])
    motion = clip.with_channels(channels)
    want = _row_by_row(motion)
    assert format_bvh(motion) == want
    for block in (1, 3, 1000):
        assert "".join(iter_bvh(motion, block)) == want
    save_bvh(motion, tmp_path / "out.bvh")
    assert (tmp_path / "out.bvh").read_bytes() == want.encode("utf-8")
