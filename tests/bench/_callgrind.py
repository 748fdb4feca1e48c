"""Instructions per call, counted by valgrind's callgrind: the same count on every run, where
wall-clock medians on a shared machine move by more than the differences being looked for.

A child script is run twice under callgrind, doing its work once (warm-up) and then 1 + N
times; the difference divided by N is one call, without interpreter start-up and imports.
Instructions are not seconds (page faults and cache misses are not in them); the wall-clock
benches stay the reference, this is the tie-breaker.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path


def available() -> bool:
    return shutil.which("valgrind") is not None


def instructions(script: Path, args: list[str], env: dict | None = None) -> int:
    """Instructions callgrind counted for one run of ``python script *args``."""
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run(
            [
                "valgrind",
                "--tool=callgrind",
                f"--callgrind-out-file={tmp}/cg.out",
                sys.executable,
                str(script),
                *args,
            ],
            capture_output=True,
            text=True,
            check=True,
            # A fixed hash seed: string hashing otherwise changes the count by a few %.
            env={**os.environ, "PYTHONHASHSEED": "0", **(env or {})},
        )
    match = re.search(r"Collected\s*:\s*(\d+)", out.stderr)
    if match is None:
        raise RuntimeError(f"callgrind printed no count for {script.name} {args}")
    return int(match.group(1))


def per_call(script: Path, args: list[str], n: int, env: dict | None = None) -> float | None:
    """Instructions of one call: the script's last argument is how many calls it makes after
    its warm-up one. None when the script fails (a library that cannot read the file)."""
    try:
        once = instructions(script, [*args, "0"], env)
        many = instructions(script, [*args, str(n)], env)
    except subprocess.CalledProcessError:
        return None
    return (many - once) / n
