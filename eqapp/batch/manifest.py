"""The batch manifest: which outputs are up to date, so ``--resume`` skips them.

One JSON line per written output, appended (and flushed to disk) after the output is in
place, so a batch stopped at any moment leaves a manifest that never claims an output it
did not finish. An entry counts only while the input's hash, the recipe's hash and the
output's hash on disk all still match; the last line for an output wins.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

MANIFEST_NAME = "manifest.jsonl"


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def recipe_hash(recipe: dict, base: str, source_hashes: dict[str, str], version: str) -> str:
    """A hash of everything that decides an output besides the input clip: the validated
    recipe with its base source left out (each input replaces it), the content of the
    other sources (not their paths) and the eqapp version."""
    spec = {k: v for k, v in recipe.items() if k != "sources"}
    spec["base"] = None
    spec["sources"] = {n: source_hashes[n] for n in sorted(source_hashes) if n != base}
    spec["eqapp"] = version
    return sha256(json.dumps(spec, sort_keys=True, default=str).encode("utf-8"))


class Manifest:
    """The manifest in ``out_dir``: ``up_to_date`` to skip, ``record`` after each write."""

    def __init__(self, out_dir: Path):
        self.out_dir = Path(out_dir)
        self.path = self.out_dir / MANIFEST_NAME
        self.entries: dict[str, dict] = {}
        if self.path.is_file():
            self._read()

    def _read(self) -> None:
        for line in self.path.read_text(encoding="utf-8", errors="replace").splitlines():
            try:
                entry = json.loads(line)
                self.entries[str(entry["output"])] = entry
            except (ValueError, KeyError, TypeError):
                continue  # a line cut short by a crash: that output is simply redone

    def up_to_date(self, rel: str, input_sha: str, recipe_sha: str) -> bool:
        entry = self.entries.get(rel)
        if not entry or entry.get("input_sha256") != input_sha:
            return False
        if entry.get("recipe_sha256") != recipe_sha:
            return False
        try:
            data = (self.out_dir / rel).read_bytes()
        except OSError:
            return False
        return sha256(data) == entry.get("output_sha256")

    def record(self, rel: str, input_sha: str, recipe_sha: str, output_sha: str) -> None:
        entry = {
            "output": rel,
            "input_sha256": input_sha,
            "recipe_sha256": recipe_sha,
            "output_sha256": output_sha,
        }
        self.entries[rel] = entry
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(entry) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
