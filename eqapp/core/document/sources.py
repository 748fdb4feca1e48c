"""Source files as they were read: size and content hash, recorded in recipes and checked
when a recipe replays, so an edit is never replayed silently against a changed clip."""

from __future__ import annotations

import hashlib
import os
import warnings
from collections.abc import Mapping
from pathlib import Path

from .state import SourceStamp

STAMP_KEYS = ("size", "sha256")
_CHUNK = 1 << 20


class SourceChangedWarning(UserWarning):
    """A recipe's source file is not the one the recipe was saved with."""


def stamp_file(path: str | os.PathLike) -> SourceStamp:
    """The file's size and sha256, read in chunks (a clip of 3,000 frames: ~2 MB, ~5 ms)."""
    digest = hashlib.sha256()
    size = 0
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            digest.update(chunk)
            size += len(chunk)
    return SourceStamp(size, digest.hexdigest())


def stamp_dict(stamp: SourceStamp) -> dict:
    """What a recipe's source records: {"size": bytes, "sha256": hex}."""
    return {"size": stamp.size, "sha256": stamp.sha256}


def source_change(path: str | os.PathLike, spec: Mapping) -> str | None:
    """Why the file at ``path`` is not the one ``spec`` (a recipe's source) recorded, or None
    when it is, or when the recipe recorded nothing (hand-written recipes need not)."""
    if not any(k in spec for k in STAMP_KEYS):
        return None
    try:
        now = stamp_file(path)
    except OSError as exc:
        return f"{path}: cannot be read ({exc.strerror or exc})"
    if "size" in spec and spec["size"] != now.size:
        return (
            f"{path} changed since the recipe was saved ({spec['size']} bytes then, {now.size} now)"
        )
    if "sha256" in spec and spec["sha256"] != now.sha256:
        return f"{path} changed since the recipe was saved (same size, other content)"
    return None


def check_stamp_keys(spec: Mapping, where: str) -> None:
    """A ValueError naming the key if a recorded size or hash has the wrong type."""
    size, sha = spec.get("size", 0), spec.get("sha256", "0" * 64)
    if not isinstance(size, int) or isinstance(size, bool) or size < 0:
        raise ValueError(f"{where}.size: must be a whole number of bytes, got {size!r}")
    if not (isinstance(sha, str) and len(sha) == 64 and all(c in "0123456789abcdef" for c in sha)):
        raise ValueError(f"{where}.sha256: must be 64 lowercase hex digits")


def warn_if_changed(path: str | os.PathLike, spec: Mapping) -> None:
    """Replay's check (API and CLI): one SourceChangedWarning when the source changed."""
    message = source_change(path, spec)
    if message is not None:
        warnings.warn(message, SourceChangedWarning, stacklevel=3)


def changed_sources(recipe: Mapping) -> list[str]:
    """The window's check: one message per source of a loaded recipe that changed."""
    out = []
    for spec in recipe.get("sources", {}).values():
        message = source_change(Path(spec["path"]), spec)
        if message is not None:
            out.append(message)
    return out
