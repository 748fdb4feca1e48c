"""What the headless commands share: refusing to write over an input, and JSON that is JSON."""

from __future__ import annotations

import json
import math
import os


def refuse_overwrite(output: str | os.PathLike, inputs: dict[str, str | os.PathLike]) -> None:
    """ValueError naming ``output`` if it is one of ``inputs`` ({what: path}): the same path,
    a symbolic link to it or a hard link of it (same device and inode). The commands call this
    unless ``--force`` is given."""
    out_id, out_real = _identity(output)
    for what, path in inputs.items():
        in_id, in_real = _identity(path)
        if (out_id is not None and out_id == in_id) or out_real == in_real:
            raise ValueError(
                f"{os.fspath(output)}: this is {what} ({os.fspath(path)}); writing it would "
                f"destroy an input. Choose another output, or pass --force"
            )


def _identity(path: str | os.PathLike) -> tuple[tuple[int, int] | None, str]:
    real = os.path.realpath(path)
    try:
        info = os.stat(path)
    except (OSError, ValueError):
        return None, real
    return (info.st_dev, info.st_ino), real


def dumps(obj) -> str:
    """Indented JSON; non-finite floats become null, so the output is always valid JSON."""
    return json.dumps(_finite(obj), indent=2, allow_nan=False)


def _finite(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj
