"""`eqapp render`: a PNG of the asked size showing the skeleton, through the same renderer."""

from __future__ import annotations

import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np

from eqapp.cli import main

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "resources" / "clips" / "sample_walk.bvh"
RECIPE = REPO / "resources" / "recipes" / "longer_steps.json"


def read_png(path: Path) -> np.ndarray:
    """Decode the 8-bit RGB PNGs eqapp writes (filter type 0 rows)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, chunks = 8, {}
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        chunks.setdefault(kind, b"")
        chunks[kind] += data[pos + 8 : pos + 8 + length]
        pos += 12 + length
    width, height = struct.unpack(">II", chunks[b"IHDR"][:8])
    raw = np.frombuffer(zlib.decompress(chunks[b"IDAT"]), dtype=np.uint8)
    rows = raw.reshape(height, 1 + 3 * width)
    assert np.all(rows[:, 0] == 0), "only unfiltered rows expected"
    return rows[:, 1:].reshape(height, width, 3)


def orange(pixels: np.ndarray) -> np.ndarray:
    p = pixels.astype(int)
    return (p[..., 0] > 170) & (p[..., 1] < 150) & (p[..., 2] < 90)


def test_render_writes_a_png_of_the_size_showing_the_skeleton(tmp_path, capsys):
    out = tmp_path / "frame.png"
    assert main(["render", str(SAMPLE), "--frame", "40", "-o", str(out), "--size", "320x200"]) == 0
    pixels = read_png(out)
    assert pixels.shape == (200, 320, 3)
    mask = orange(pixels)
    assert mask.sum() > 150
    ys, xs = np.nonzero(mask)
    assert 0.15 * 200 < ys.mean() < 0.85 * 200 and 0.2 * 320 < xs.mean() < 0.8 * 320
    assert np.ptp(ys) > 0.3 * 200  # a standing figure, not a speck
    assert pixels[2].mean() > 60  # the sky is not black


def test_render_with_a_recipe_shows_the_ghost_beside_the_edit(tmp_path):
    out = tmp_path / "edit.png"
    assert (
        main(
            [
                "render",
                str(SAMPLE),
                "--frame",
                "40",
                "-o",
                str(out),
                "--size",
                "400x240",
                "--recipe",
                str(RECIPE),
            ]
        )
        == 0
    )
    p = read_png(out).astype(int)
    ghost = (p[..., 2] > p[..., 0] + 40) & (p[..., 2] > 150) & ~orange(p)
    assert orange(p).sum() > 100 and ghost.sum() > 100


def test_render_errors_are_one_line_exit_2(tmp_path):
    for args in (["--frame", "9999"], ["--size", "huge"], ["--size", "5x5"]):
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "eqapp",
                "render",
                str(SAMPLE),
                "-o",
                str(tmp_path / "x.png"),
                *args,
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert done.returncode == 2, args
        assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
        assert not (tmp_path / "x.png").exists()
