import os

import numpy as np
import pytest

from eqapp.render import write_png


def test_round_trip(tmp_path, decode_png):
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, size=(37, 53, 3), dtype=np.uint8)
    path = tmp_path / "x.png"
    write_png(path, img)
    data = path.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n")
    np.testing.assert_array_equal(decode_png(data), img)


def test_overwrites_atomically_and_leaves_no_temp_file(tmp_path, decode_png):
    path = tmp_path / "x.png"
    path.write_bytes(b"old")
    write_png(str(path), np.zeros((2, 3, 3), dtype=np.uint8))
    assert decode_png(path.read_bytes()).shape == (2, 3, 3)
    assert os.listdir(tmp_path) == ["x.png"]


@pytest.mark.parametrize(
    "bad",
    [np.zeros((4, 4), np.uint8), np.zeros((4, 4, 3), np.float32), np.zeros((0, 4, 3), np.uint8)],
)
def test_bad_arrays_raise_and_write_nothing(tmp_path, bad):
    with pytest.raises(ValueError):
        write_png(tmp_path / "x.png", bad)
    assert os.listdir(tmp_path) == []
