"""Which clips a batch reads and where each output goes.

INPUTS are files, folders (searched recursively for ``*.bvh``) or glob patterns. Outputs
mirror the input tree: each clip's path relative to the inputs' common folder is its path
under OUTDIR. Nothing is ever written over an input: the same file, a symbolic link to it
or a hard link of it all count as the input.
"""

from __future__ import annotations

import glob
import os
from dataclasses import dataclass
from pathlib import Path

BVH_SUFFIX = ".bvh"


@dataclass(frozen=True)
class Clip:
    """One input clip: ``path`` to read, ``rel`` its place in the mirrored tree."""

    path: Path
    rel: Path

    def output(self, out_dir: Path) -> Path:
        return out_dir / self.rel


def discover(inputs: list[str | os.PathLike], out_dir: Path) -> list[Clip]:
    """The clips named by ``inputs``, each once, in a stable order. An ``out_dir`` inside an
    input folder holds a previous batch's outputs: its files are left out. Raises
    ValueError naming an input that matches nothing."""
    out_dir = Path(out_dir).absolute()
    found: dict[Path, Path] = {}  # resolved file → the path as found
    roots = []
    for item in inputs:
        root, files = _expand(str(item))
        roots.append(root)
        nested = out_dir != root and out_dir.is_relative_to(root)
        for f in files:
            if not (nested and f.is_relative_to(out_dir)):
                found.setdefault(f.resolve(), f)
    if not found:
        raise ValueError("no .bvh clips found in the inputs given")
    common = Path(os.path.commonpath([str(r) for r in roots]))
    clips = [Clip(f, f.relative_to(common)) for f in found.values()]
    return sorted(clips, key=lambda c: c.rel.as_posix())


def _expand(item: str) -> tuple[Path, list[Path]]:
    """(the folder outputs are relative to, the files) of one INPUT."""
    path = Path(item).absolute()
    if path.is_dir():
        return path, _bvh_files(path)
    if path.is_file():
        return path.parent, [path]
    if glob.has_magic(item):
        files = []
        for match in sorted(glob.glob(item, recursive=True)):
            m = Path(match).absolute()
            files += _bvh_files(m) if m.is_dir() else [m] if m.is_file() else []
        if files:
            return _glob_root(item), files
        raise ValueError(f"{item}: the pattern matches no file")
    raise ValueError(f"{item}: no such file or folder")


def _bvh_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.suffix.lower() == BVH_SUFFIX and p.is_file())


def _glob_root(pattern: str) -> Path:
    """The longest leading part of ``pattern`` without wildcards."""
    parts = []
    for part in Path(pattern).parts:
        if glob.has_magic(part):
            break
        parts.append(part)
    return Path(*parts).absolute() if parts else Path.cwd()


def check_no_overwrite(clips: list[Clip], out_dir: Path, protected: list[Path]) -> None:
    """Raise ValueError if any output would be one of the inputs or ``protected`` files
    (the recipe and its sources), as the same path, a symbolic link or a hard link."""
    guarded = {_identity(p): p for p in [*(c.path for c in clips), *protected]}
    guarded.pop(None, None)
    for clip in clips:
        out = clip.output(out_dir)
        hit = guarded.get(_identity(out))
        if hit is not None:
            raise ValueError(
                f"{out}: the output would overwrite the input {hit}; choose another output folder"
            )


def _identity(path: Path) -> tuple[int, int] | None:
    """(device, inode) of the file ``path`` leads to (links followed), None if none."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_dev, st.st_ino
