"""Write PNG files with zlib and struct only; the write is atomic (temp file, then rename)."""

from __future__ import annotations

import os
import struct
import zlib

import numpy as np

from ..core.motion.atomic import atomic_write_bytes

__all__ = ["PNG_SIGNATURE", "encode_png", "write_png"]

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _chunk(kind: bytes, payload: bytes) -> bytes:
    crc = zlib.crc32(payload, zlib.crc32(kind)) & 0xFFFFFFFF
    return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", crc)


def encode_png(rgb: np.ndarray, level: int = 6) -> bytes:
    """PNG bytes of an (H, W, 3) uint8 image (rows top first), 8-bit RGB, no filtering."""
    img = np.asarray(rgb)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise ValueError(f"expected an (H, W, 3) uint8 array, got {img.shape} {img.dtype}")
    h, w = img.shape[:2]
    if h == 0 or w == 0:
        raise ValueError("cannot write an empty image")
    rows = np.zeros((h, 1 + 3 * w), dtype=np.uint8)  # filter byte 0 ("None") per row
    rows[:, 1:] = img.reshape(h, 3 * w)
    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)  # 8-bit, truecolour
    return b"".join(
        [
            PNG_SIGNATURE,
            _chunk(b"IHDR", header),
            _chunk(b"IDAT", zlib.compress(rows.tobytes(), level)),
            _chunk(b"IEND", b""),
        ]
    )


def write_png(path: str | os.PathLike, rgb: np.ndarray) -> None:
    """Write ``rgb`` (H, W, 3) uint8 to ``path`` as PNG, replacing any file there atomically
    (:func:`eqapp.core.motion.atomic.atomic_write_bytes`: mode kept, a new file by the umask)."""
    atomic_write_bytes(path, encode_png(rgb))
