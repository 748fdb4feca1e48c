"""Bundled files (sample clips, example recipes), found wherever the package is installed."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

_SOURCE_TREE = Path(__file__).resolve().parent.parent / "resources"


def _root() -> Path:
    installed = resources.files("eqapp") / "_resources"
    if installed.is_dir():
        return Path(str(installed))
    return _SOURCE_TREE  # an editable install or a source checkout


def resource_path(kind: str, name: str) -> Path:
    """The path of a bundled file; the error lists the names that exist."""
    folder = _root() / kind
    path = folder / name
    if not path.is_file():
        known = sorted(p.name for p in folder.glob("*")) if folder.is_dir() else []
        raise FileNotFoundError(
            f"no bundled {kind} file {name!r}; known: {', '.join(known) or 'none'}"
        )
    return path


def sample_clip() -> Path:
    return resource_path("clips", "sample_walk.bvh")
