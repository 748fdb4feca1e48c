"""load_bvh streams a well-formed file (its bytes are never held whole beside the channels):
what it returns is what parse_bvh returns for the same bytes — the values to the bit, the
warnings, the skeleton — on every real clip and on the exporters' quirks, and a fault is
reported exactly as parse_bvh reports it."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from eqapp.core.motion.bvh import BVHError, format_bvh, load_bvh, parse_bvh


def _assert_same(a, b) -> None:
    assert a.channels.dtype == b.channels.dtype
    assert a.channels.tobytes() == b.channels.tobytes()
    assert a.warnings == b.warnings
    assert a.frame_time == b.frame_time
    assert a.skeleton.names == b.skeleton.names
    assert a.skeleton.channels == b.skeleton.channels
    assert a.skeleton.offsets.tobytes() == b.skeleton.offsets.tobytes()
    np.testing.assert_array_equal(a.skeleton.parents, b.skeleton.parents)
    assert a.skeleton.end_sites == b.skeleton.end_sites
    assert a.source == b.source


def test_every_clip_loads_as_parse_bvh_reads_its_bytes(clip_path):
    _assert_same(load_bvh(clip_path), parse_bvh(clip_path.read_bytes(), clip_path))


def _quirks(text: str) -> dict[str, bytes]:
    head, _, body = text.partition("MOTION\n")
    frames_line, time_line, *rows = body.split("\n")
    rows = [r for r in rows if r]
    motion = "MOTION\n" + frames_line + "\n" + time_line + "\n"
    return {
        "crlf": text.replace("\n", "\r\n").encode(),
        "blank lines inside and after": (
            head + motion + "\n".join(rows[:3]) + "\n\n" + "\n".join(rows[3:]) + "\n\n \n"
        ).encode(),
        "no final newline": text.rstrip("\n").encode(),
        "tabs and runs of spaces": (
            head + motion + "\n".join(r.replace(" ", " \t  ") for r in rows) + "\n"
        ).encode(),
        "blank line before Frame Time": (
            head + "MOTION\n" + frames_line + "\n\n" + time_line + "\n" + "\n".join(rows) + "\n"
        ).encode(),
        "byte-order mark": b"\xef\xbb\xbf" + text.encode(),
        "CR-only line ends": text.replace("\n", "\r").encode(),
        "a header over the first read": (
            head.replace("HIERARCHY\n", "HIERARCHY\n" + " " * 70_000 + "\n", 1)
            + motion
            + "\n".join(rows)
            + "\n"
        ).encode(),
        "one value short": (head + motion + "\n".join(rows[:-1]) + "\n" + rows[-1][:-9]).encode(),
        "a word among the numbers": (
            head + motion + "\n".join(rows[:5]) + "\nx" + "\n".join(rows[5:]) + "\n"
        ).encode(),
        "frames missing": (head + motion + "\n".join(rows[:-2]) + "\n").encode(),
        "no MOTION": head.encode(),
        "empty": b"",
    }


QUIRKS = (
    "crlf",
    "blank lines inside and after",
    "no final newline",
    "tabs and runs of spaces",
    "blank line before Frame Time",
    "byte-order mark",
    "CR-only line ends",
    "a header over the first read",
    "one value short",
    "a word among the numbers",
    "frames missing",
    "no MOTION",
    "empty",
)


@pytest.mark.parametrize("quirk", QUIRKS)
def test_quirks_and_faults_as_parse_bvh(clip, tmp_path, quirk):
    motion = load_bvh(clip("cmu_02_01_walk"))
    motion = motion.with_channels(motion.channels[:40])
    quirks = _quirks(format_bvh(motion))
    assert set(quirks) == set(QUIRKS)
    data = quirks[quirk]
    path = tmp_path / "clip.bvh"
    path.write_bytes(data)
    try:
        expected = parse_bvh(data, path)
    except BVHError as exc:
        with pytest.raises(BVHError) as raised:
            load_bvh(path)
        assert str(raised.value) == str(exc) and raised.value.line == exc.line
        return
    _assert_same(load_bvh(path), expected)


def test_the_file_is_not_held_whole_beside_the_channels(clip):
    path = clip("cmu_01_01_playground_forward_jumps")
    load_bvh(path)  # warm
    tracemalloc.start()
    try:
        motion = load_bvh(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    # the file is about as many bytes as its channels; whole beside them the peak was 2.1x
    assert path.stat().st_size > 0.9 * motion.channels.nbytes
    assert peak < 1.5 * motion.channels.nbytes
