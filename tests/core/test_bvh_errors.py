"""Bad input: eqapp.BVHError (a ValueError) naming the line and what was expected.

The valid base file is conftest's TINY: hierarchy on lines 1-15, MOTION on line 16,
"Frames: 2" on 17, "Frame Time: 0.04" on 18, and the two frames of 9 values on 19 and 20.
"""

from __future__ import annotations

import time

import pytest

import eqapp
from eqapp.core.motion.bvh import parse_bvh

FRAME1 = "1 2 3 0 0 0 0 0 0"
FRAME2 = "4 5 6 10 20 30 40 50 60"


def bvh_error(data) -> eqapp.BVHError:
    with pytest.raises(eqapp.BVHError) as info:
        parse_bvh(data)
    return info.value


def test_bvh_error_is_a_value_error():
    assert issubclass(eqapp.BVHError, ValueError)


def test_error_names_the_file_and_line(tiny_text, write_bvh):
    path = write_bvh(tiny_text.replace(FRAME2, "4 5 6"))
    with pytest.raises(eqapp.BVHError) as info:
        eqapp.load_bvh(path)
    e = info.value
    assert (e.path, e.line) == (str(path), 20)
    assert str(e).startswith(f"{path}:20: ")


def test_truncated_motion(tiny_text):
    e = bvh_error(tiny_text.replace(FRAME2 + "\n", ""))
    assert e.line == 19
    assert "truncated" in str(e) and "says 2" in str(e) and "only 1" in str(e)


def test_truncated_in_the_middle_of_a_line(tiny_text):
    e = bvh_error(tiny_text.replace(FRAME2 + "\n", "4 5 6 1"))
    assert e.line == 20
    assert "expected 9 values" in str(e) and "found 4" in str(e)


def test_too_few_values_on_a_line(tiny_text):
    e = bvh_error(tiny_text.replace(FRAME2, "4 5 6 10 20 30 40 50"))
    assert e.line == 20
    assert str(e) == "line 20: expected 9 values on this frame line, found 8"


def test_too_many_values_on_a_line(tiny_text):
    e = bvh_error(tiny_text.replace(FRAME1, FRAME1 + " 7"))
    assert e.line == 19
    assert "expected 9 values" in str(e) and "found 10" in str(e)


def test_unknown_channel_name(tiny_text):
    e = bvh_error(tiny_text.replace("Yrotation Xrotation\n    End", "Yrotation Wrotation\n    End"))
    assert e.line == 9
    assert "unknown channel name 'Wrotation'" in str(e) and "Xrotation" in str(e)


def test_channel_count_disagrees_with_names(tiny_text):
    e = bvh_error(tiny_text.replace("CHANNELS 3", "CHANNELS 4"))
    assert e.line == 10  # the fourth "channel name" is the End keyword on the next line
    assert "unknown channel name 'End'" in str(e)


def test_extra_closing_brace(tiny_text):
    e = bvh_error(tiny_text.replace("}\nMOTION", "}\n}\nMOTION"))
    assert e.line == 16
    assert "expected 'ROOT' or 'MOTION', found '}'" in str(e)


def test_missing_closing_brace(tiny_text):
    e = bvh_error(tiny_text.replace("    }\n  }\n}", "    }\n}"))
    assert e.line == 14
    assert "ends early" in str(e) and "unbalanced braces" in str(e)


def test_missing_motion(tiny_text):
    e = bvh_error(tiny_text.replace("MOTION\n", ""))
    assert e.line == 16
    assert "'MOTION'" in str(e) and "'Frames:'" in str(e)


def test_hierarchy_without_motion_at_all(tiny_text):
    e = bvh_error(tiny_text[: tiny_text.index("MOTION")])
    assert e.line == 16
    assert "missing MOTION section" in str(e)


def test_missing_frames(tiny_text):
    e = bvh_error(tiny_text.replace("Frames: 2\n", ""))
    assert e.line == 17
    assert "expected 'Frames: N'" in str(e) and "Frame Time" in str(e)


def test_missing_frame_time(tiny_text):
    e = bvh_error(tiny_text.replace("Frame Time: 0.04\n", ""))
    assert e.line == 18
    assert "expected 'Frame Time: T'" in str(e)


@pytest.mark.parametrize("value", ["0", "-0.04", "0.0"])
def test_zero_or_negative_frame_time(tiny_text, value):
    e = bvh_error(tiny_text.replace("Frame Time: 0.04", f"Frame Time: {value}"))
    assert e.line == 18
    assert "'Frame Time:' must be a positive number" in str(e)


def test_non_numeric_frame_count(tiny_text):
    e = bvh_error(tiny_text.replace("Frames: 2", "Frames: two"))
    assert e.line == 17
    assert "whole number" in str(e) and "'two'" in str(e)


@pytest.mark.parametrize("token", ["six", "6,0", "0x6", "--6"])
def test_non_numeric_value(tiny_text, token):
    e = bvh_error(tiny_text.replace(FRAME2, f"4 5 {token} 10 20 30 40 50 60"))
    assert e.line == 20
    assert f"expected a number in channel 3, found {token!r}" in str(e)


def test_non_numeric_offset(tiny_text):
    e = bvh_error(tiny_text.replace("OFFSET 0 10 0", "OFFSET 0 ten 0"))
    assert e.line == 8
    assert "expected a number in OFFSET" in str(e)


@pytest.mark.parametrize("token", ["nan", "NaN", "inf", "-inf", "1e999"])
def test_nan_or_infinity(tiny_text, token):
    e = bvh_error(tiny_text.replace(FRAME2, f"4 5 6 {token} 20 30 40 50 60"))
    assert e.line == 20
    assert "NaN or infinite value" in str(e) and "channel 4" in str(e)


def test_nan_offset(tiny_text):
    e = bvh_error(tiny_text.replace("OFFSET 0 10 0", "OFFSET 0 nan 0"))
    assert e.line == 8
    assert "NaN or infinity" in str(e)


def test_frames_count_larger_than_the_data(tiny_text):
    e = bvh_error(tiny_text.replace("Frames: 2", "Frames: 3"))
    assert e.line == 20
    assert "says 3" in str(e) and "only 2" in str(e)


def test_frames_count_smaller_than_the_data(tiny_text):
    e = bvh_error(tiny_text.replace("Frames: 2", "Frames: 1"))
    assert e.line == 20  # the first frame beyond the count
    assert "says 1" in str(e) and "has 2 frame lines" in str(e)


def test_zero_frames(tiny_text):
    e = bvh_error(tiny_text.replace("Frames: 2", "Frames: 0"))
    assert e.line == 17
    assert "at least 1" in str(e)


def test_duplicate_joint_names(tiny_text):
    e = bvh_error(tiny_text.replace("JOINT Chest", "JOINT Hips"))
    assert e.line == 6
    assert "duplicate joint name 'Hips'" in str(e) and "line 2" in str(e)


@pytest.mark.parametrize("frames", [10**12, 10**7, 2**63])
def test_absurd_frame_count_fails_fast(tiny_text, frames):
    start = time.perf_counter()
    e = bvh_error(tiny_text.replace("Frames: 2", f"Frames: {frames}"))
    assert time.perf_counter() - start < 0.5
    assert e.line == 17
    assert f"'Frames: {frames}' promises" in str(e) and "truncated file or corrupt header" in str(e)


def test_absurd_frame_count_in_a_file(tiny_text, write_bvh):
    path = write_bvh(tiny_text.replace("Frames: 2", "Frames: 1000000000000"))
    start = time.perf_counter()
    with pytest.raises(eqapp.BVHError) as info:
        eqapp.load_bvh(path)
    assert time.perf_counter() - start < 0.5
    assert info.value.line == 17


@pytest.mark.parametrize("data", [b"", b"   \n\r\n\t"], ids=["empty", "whitespace"])
def test_empty_file(data, write_bvh):
    with pytest.raises(eqapp.BVHError) as info:
        eqapp.load_bvh(write_bvh(data))
    assert info.value.line == 1
    assert "empty" in str(info.value)


def test_binary_file(write_bvh):
    data = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + bytes(range(256)) * 4
    with pytest.raises(eqapp.BVHError) as info:
        eqapp.load_bvh(write_bvh(data))
    assert info.value.line == 3  # the line of the first NUL byte
    assert "binary file" in str(info.value)


def test_text_that_is_not_bvh():
    e = bvh_error("name,x,y\nhips,1,2\n")
    assert e.line == 1
    assert "expected 'HIERARCHY'" in str(e)


def test_missing_file(tmp_path):
    with pytest.raises(eqapp.BVHError) as info:
        eqapp.load_bvh(tmp_path / "nowhere.bvh")
    assert "cannot read the file" in str(info.value)
    assert "nowhere.bvh" in str(info.value)
