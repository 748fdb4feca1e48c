"""Renderer tests run on a standalone EGL context (Mesa llvmpipe works); every test checks
that it leaves no GL error behind."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest

from eqapp.render import SkeletonScene, headless
from eqapp.render.png import PNG_SIGNATURE


@pytest.fixture
def ctx():
    """The headless context, current for one test only: left current, it would stop the
    window tests' Qt contexts from becoming current when they run after these."""
    with headless() as context:
        yield context


@pytest.fixture(autouse=True)
def _no_gl_errors(ctx):
    assert ctx.error == "GL_NO_ERROR"
    yield
    assert ctx.error == "GL_NO_ERROR"


@pytest.fixture
def scene(ctx):
    s = SkeletonScene(ctx)
    yield s
    s.release()


@pytest.fixture
def fbo(ctx):
    """A plain 320x240 framebuffer. Unbound before release: moderngl re-binds the current
    framebuffer when it makes the next one, and binding a deleted one is a GL error."""
    target = ctx.simple_framebuffer((320, 240))
    yield target
    ctx.detect_framebuffer(0).use()
    target.release()


@pytest.fixture
def stick_figure():
    """Five joints: hips at 90 cm, the spine up to 160 cm, two legs down to the ground."""
    positions = np.array(
        [[0, 90, 0], [0, 160, 0], [-12, 0, 0], [12, 0, 0], [0, 178, 0]], dtype=np.float64
    )
    parents = np.array([-1, 0, 0, 0, 1])
    return positions, parents


def _colour_mask(img: np.ndarray, rgb, tol: float = 0.12) -> np.ndarray:
    """Pixels whose chromaticity (colour / brightest channel) is within ``tol`` of ``rgb``'s."""
    px = img.astype(np.float64) / 255.0
    ref = np.asarray(rgb, dtype=np.float64)
    chroma = px / np.maximum(px.max(axis=-1, keepdims=True), 1e-6)
    return (np.abs(chroma - ref / ref.max()).max(axis=-1) < tol) & (px.max(axis=-1) > 0.15)


def _decode_png(data: bytes) -> np.ndarray:
    """Minimal decoder for the 8-bit RGB, filter-0 PNGs write_png makes."""
    assert data[:8] == PNG_SIGNATURE
    pos, idat, header = 8, b"", None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind, payload = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length : pos + 12 + length])
        assert crc == zlib.crc32(kind + payload) & 0xFFFFFFFF
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", payload)
        elif kind == b"IDAT":
            idat += payload
        pos += 12 + length
    w, h, depth, colour_type, *_ = header
    assert (depth, colour_type) == (8, 2)
    rows = np.frombuffer(zlib.decompress(idat), dtype=np.uint8).reshape(h, 1 + 3 * w)
    assert np.all(rows[:, 0] == 0)
    return rows[:, 1:].reshape(h, w, 3)


@pytest.fixture
def colour_mask():
    return _colour_mask


@pytest.fixture
def decode_png():
    return _decode_png
