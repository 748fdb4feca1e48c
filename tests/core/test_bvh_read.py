"""The reader: every real clip, and the dialects exporters write (synthetic files in tmp_path)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import eqapp
from eqapp.core.motion.bvh import load_bvh, parse_bvh

# -- real clips -----------------------------------------------------------------------------


def _data_lines(path) -> list[list[float]]:
    """The frame lines of a BVH file, read naively: everything after 'Frame Time:'."""
    lines = path.read_bytes().decode("latin-1").splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip().startswith("Frame Time"))
    return [[float(v) for v in line.split()] for line in lines[start + 1 :] if line.strip()]


def test_real_clip_counts(clip_path, clip_spec):
    joints, end_sites, frames, channels, frame_time, orders = clip_spec
    m = load_bvh(clip_path)
    assert m.skeleton.n_joints == joints
    assert len(m.skeleton.end_sites) == end_sites
    assert m.n_frames == frames
    assert m.skeleton.n_channels == channels
    assert m.channels.shape == (frames, channels)
    assert m.frame_time == pytest.approx(frame_time, rel=1e-9)
    assert {o for o in m.skeleton.rotation_orders if o} == orders
    assert m.skeleton.parents[0] == -1
    assert np.all(m.skeleton.parents[1:] < np.arange(1, joints))  # parents come first


def test_real_clip_values_match_a_naive_read(clip_path):
    m = load_bvh(clip_path)
    rows = _data_lines(clip_path)
    assert len(rows) == m.n_frames
    for f in (0, 1, m.n_frames // 2, m.n_frames - 1):
        assert_array_equal(m.channels[f], rows[f])


def test_real_clip_is_immutable(clip):
    m = load_bvh(clip("cmu_02_01_walk"))
    with pytest.raises(ValueError):
        m.channels[0, 0] = 1.0


# -- synthetic dialects ---------------------------------------------------------------------

SIX_CHANNEL_CHILD = """HIERARCHY
ROOT Hips
{
  OFFSET 1 2 3
  CHANNELS 3 Yrotation Xrotation Zrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 6 Zrotation Xposition Yrotation Yposition Zposition Xrotation
    JOINT Head
    {
      OFFSET 0 5 0
      CHANNELS 3 Xrotation Zrotation Yrotation
      End Site
      {
        OFFSET 0 2 0
      }
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.033333
1 2 3 4 5 6 7 8 9 10 11 12
13 14 15 16 17 18 19 20 21 22 23 24
"""


def test_six_channels_on_a_child_and_three_on_the_root():
    m = parse_bvh(SIX_CHANNEL_CHILD)
    sk = m.skeleton
    assert sk.names == ("Hips", "Spine", "Head")
    assert sk.channels[0] == ("Yrotation", "Xrotation", "Zrotation")
    assert sk.channels[1] == (
        "Zrotation", "Xposition", "Yrotation", "Yposition", "Zposition", "Xrotation"
    )  # fmt: skip
    assert sk.rotation_orders == ("YXZ", "ZYX", "XZY")
    assert_array_equal(sk.channel_starts, [0, 3, 9])
    t = m.local_translations()
    # The root has no position channels: its OFFSET stands.
    assert_array_equal(t[:, 0], [[1, 2, 3], [1, 2, 3]])
    # Spine's position channels (columns 4, 6, 7 → X, Y, Z) replace its OFFSET.
    assert_array_equal(t[:, 1], [[5, 7, 8], [17, 19, 20]])
    assert_array_equal(t[:, 2], [[0, 5, 0], [0, 5, 0]])
    assert_array_equal(sk.rotation_columns[1], [3, 5, 8])


def _orders_file(orders: list[str]) -> str:
    """A chain with one joint per order, each with its rotation channels in that order."""
    lines = ["HIERARCHY"]
    for j, order in enumerate(orders):
        keyword = "ROOT" if j == 0 else "JOINT"
        pad = "  " * j
        chans = " ".join(f"{axis}rotation" for axis in order)
        lines += [f"{pad}{keyword} J{j}", pad + "{", f"{pad}  OFFSET 0 1 0"]
        lines.append(f"{pad}  CHANNELS {len(order)} {chans}")
    lines += ["  " * len(orders) + "End Site", "  " * len(orders) + "{"]
    lines += ["  " * len(orders) + "  OFFSET 0 1 0", "  " * len(orders) + "}"]
    lines += ["  " * j + "}" for j in reversed(range(len(orders)))]
    n = sum(len(o) for o in orders)
    lines += ["MOTION", "Frames: 1", "Frame Time: 0.01", " ".join(str(k) for k in range(n))]
    return "\n".join(lines) + "\n"


def test_every_rotation_order_and_mixed_orders_in_one_file():
    orders = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX", "ZX", "Y"]
    m = parse_bvh(_orders_file(orders))
    assert m.skeleton.rotation_orders == tuple(orders)
    assert m.skeleton.n_channels == 3 * 6 + 2 + 1
    assert_array_equal(m.channels[0], np.arange(21))


def test_end_sites_parent_and_offset():
    m = parse_bvh(SIX_CHANNEL_CHILD)
    (site,) = m.skeleton.end_sites
    assert site.parent == 2
    assert site.offset == (0.0, 2.0, 0.0)


def test_several_end_sites_on_one_joint(tiny_text):
    text = tiny_text.replace(
        "    End Site\n", "    End Site\n    {\n      OFFSET 1 0 0\n    }\n    End Site\n", 1
    )
    m = parse_bvh(text)
    assert [s.parent for s in m.skeleton.end_sites] == [1, 1]
    assert [s.offset for s in m.skeleton.end_sites] == [(1.0, 0.0, 0.0), (0.0, 5.0, 0.0)]


@pytest.mark.parametrize("ending", ["lf", "crlf", "mixed"])
def test_line_endings(tiny_text, write_bvh, ending):
    lines = tiny_text.splitlines()
    if ending == "lf":
        data = "\n".join(lines) + "\n"
    elif ending == "crlf":
        data = "\r\n".join(lines) + "\r\n"
    else:
        data = "".join(line + ("\r\n" if i % 2 else "\n") for i, line in enumerate(lines))
    m = load_bvh(write_bvh(data))
    assert m.skeleton.names == ("Hips", "Chest")
    assert_array_equal(m.channels, [[1, 2, 3, 0, 0, 0, 0, 0, 0], [4, 5, 6, 10, 20, 30, 40, 50, 60]])
    assert m.warnings == ()


def test_tabs_everywhere(tiny_text):
    text = tiny_text.replace("  ", "\t").replace("1 2 3 0", "1\t2\t\t3  0")
    text = text.replace("Frames: 2", "Frames:\t2").replace("OFFSET 0 10 0", "OFFSET\t0\t10\t0")
    m = parse_bvh(text)
    assert m.skeleton.offsets[1].tolist() == [0, 10, 0]
    assert m.channels[0].tolist() == [1, 2, 3, 0, 0, 0, 0, 0, 0]


def test_number_formats(tiny_text):
    text = tiny_text.replace("Frame Time: 0.04", "Frame Time: .0083333")
    text = text.replace(
        "1 2 3 0 0 0 0 0 0", "-0.0000 1.2e-05 -9.2e-007 +4 5. .5 1E2 -0 0000012.5000"
    )
    m = parse_bvh(text)
    assert m.frame_time == 0.0083333
    assert m.channels[0].tolist() == [0.0, 1.2e-05, -9.2e-07, 4.0, 5.0, 0.5, 100.0, 0.0, 12.5]


def test_blank_lines_and_trailing_spaces(tiny_text):
    lines = tiny_text.splitlines()
    # blank lines in the hierarchy, after MOTION, between the header and data, inside the
    # data and after it; trailing spaces and tabs on every line.
    lines.insert(3, "")
    lines.insert(17, "   ")
    lines.insert(20, "")
    lines.insert(22, " \t")
    text = "\n".join(line + " \t " for line in lines) + "\n\n\n"
    m = parse_bvh(text)
    assert m.n_frames == 2
    assert m.channels[1].tolist() == [4, 5, 6, 10, 20, 30, 40, 50, 60]
    assert m.warnings == ("2 blank line(s) in the motion block ignored",)


def test_one_frame_file(tiny_text):
    text = tiny_text.replace("Frames: 2", "Frames: 1").replace("4 5 6 10 20 30 40 50 60\n", "")
    m = parse_bvh(text)
    assert m.n_frames == 1
    assert m.global_positions().shape == (1, 2, 3)
    assert_allclose(m.global_positions()[0], [[1, 2, 3], [1, 12, 3]])


def test_joint_names_with_punctuation(tiny_text):
    text = tiny_text.replace("ROOT Hips", "ROOT mixamorig:Hips").replace(
        "JOINT Chest", "JOINT Bip01.L-Chest_2"
    )
    m = parse_bvh(text)
    assert m.skeleton.names == ("mixamorig:Hips", "Bip01.L-Chest_2")
    assert m.skeleton.index("Bip01.L-Chest_2") == 1


def test_braces_touching_names(tiny_text):
    text = tiny_text.replace("ROOT Hips\n{", "ROOT Hips{").replace("    }\n  }\n}", "}}}")
    m = parse_bvh(text)
    assert m.skeleton.names == ("Hips", "Chest")
    assert len(m.skeleton.end_sites) == 1


def test_missing_final_newline_is_read_with_a_warning(tiny_text, write_bvh):
    m = load_bvh(write_bvh(tiny_text.rstrip("\n")))
    assert m.channels[-1].tolist() == [4, 5, 6, 10, 20, 30, 40, 50, 60]
    assert m.warnings == ("the file does not end with a newline",)


def test_byte_order_mark_is_skipped_with_a_warning(tiny_text, write_bvh):
    m = load_bvh(write_bvh(b"\xef\xbb\xbf" + tiny_text.encode()))
    assert m.skeleton.names == ("Hips", "Chest")
    assert any("byte-order mark" in w for w in m.warnings)


def test_str_bytes_and_path_agree(tiny_text, write_bvh):
    path = write_bvh(tiny_text)
    a = eqapp.load_bvh(path)
    b = eqapp.parse_bvh(tiny_text)
    c = eqapp.load_bvh(str(path))
    assert_array_equal(a.channels, b.channels)
    assert_array_equal(a.channels, c.channels)
    assert a.source == str(path)
    assert b.source is None


@pytest.mark.parametrize(
    "ending",
    ["\n", "", "\n\n\n", "\r\n", "\r\n\r\n", "  ", "\n  ", "\n \t\n", " \n\n"],
    ids=repr,
)
def test_whitespace_after_the_last_frame_is_not_a_blank_line(tiny_text, ending):
    m = parse_bvh(tiny_text.rstrip("\n") + ending)
    assert m.channels[-1].tolist() == [4, 5, 6, 10, 20, 30, 40, 50, 60]
    assert not any("blank line" in w for w in m.warnings)


@pytest.mark.parametrize("blank", ["\n", "\r\n", "  \n", "\n\n", "\t\r\n\n\n"], ids=repr)
def test_blank_lines_between_frames_are_counted(tiny_text, blank):
    frame2 = "4 5 6 10 20 30 40 50 60"
    m = parse_bvh(tiny_text.replace(frame2, blank + frame2))
    assert m.channels[-1].tolist() == [4, 5, 6, 10, 20, 30, 40, 50, 60]
    assert m.warnings == (f"{blank.count(chr(10))} blank line(s) in the motion block ignored",)


def test_a_long_run_of_whitespace_at_the_end_is_read(tiny_text):
    # More trailing whitespace than the tail the fast path looks at: the exact path reads it.
    m = parse_bvh(tiny_text + " \n" * 5000)
    assert m.n_frames == 2
    assert not any("blank line" in w for w in m.warnings)


@pytest.mark.parametrize(
    "frame2",
    [
        "4 5 6 10 20 30 40 50 60",
        "4  5 6 10 20 30 40 50 60",
        " 4 5 6 10 20 30 40 50 60 ",
        "4\t5 6 10 20 30 40 50 60",
        "4 5 6 10 20 30 40 50 60\t",
    ],
    ids=["single", "double", "around", "tab", "trailing-tab"],
)
@pytest.mark.parametrize("frame1_spacing", [" ", "  "], ids=["first-single", "first-double"])
def test_any_spacing_on_any_line_reads_the_same(tiny_text, frame2, frame1_spacing):
    # The reader splits on single spaces when the first frame line is spaced so, and must
    # fall back, never misread, when a later line is not.
    text = tiny_text.replace("1 2 3 0 0 0 0 0 0", frame1_spacing.join("123000000"))
    text = text.replace("4 5 6 10 20 30 40 50 60", frame2)
    m = parse_bvh(text)
    assert m.channels.tolist() == [[1, 2, 3, 0, 0, 0, 0, 0, 0], [4, 5, 6, 10, 20, 30, 40, 50, 60]]
    assert m.warnings == ()


def test_real_clips_read_the_same_with_their_spacing_changed(clip_path):
    # Double every space: the single-space reader cannot be used and the values must agree.
    data = clip_path.read_bytes()
    start = data.index(b"Frame Time")
    respaced = data[:start] + data[start:].replace(b" ", b"  ")
    a, b = parse_bvh(data), parse_bvh(respaced)
    assert_array_equal(a.channels, b.channels)
