"""BVH parse cost in CPU instructions, eqapp against pybvh and the np.loadtxt floor.

Run by hand (needs valgrind; not collected by pytest):

    python tests/bench/bench_bvh_instructions.py            # the two long CMU clips
    python tests/bench/bench_bvh_instructions.py --all

bench_bvh.py's wall-clock medians move by ±5 % between runs on a shared machine, which is
the size of the difference that matters between eqapp and pybvh (both convert the numbers
with np.loadtxt); see _callgrind.py for how the instructions are counted.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve()
sys.path.insert(0, str(HERE.parent))

import _callgrind  # noqa: E402
from bench_bvh import CANDIDATES, LONGEST  # noqa: E402

CHILD = """
import sys
sys.path.insert(0, {bench!r})
import bench_bvh
from pathlib import Path
path, library, n = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3])
parse = {{"eqapp": bench_bvh.eqapp_parse, "pybvh": bench_bvh.pybvh_parse,
          "loadtxt": bench_bvh.floor_parse}}[library]
for _ in range(1 + n):
    parse(path)
"""


def per_parse(script: Path, path: Path, library: str, n: int) -> float | None:
    """Instructions per parse, or None when the library cannot read the file."""
    return _callgrind.per_call(script, [str(path), library], n)


def cell(count: float | None, eq: float) -> str:
    return "fails" if count is None else f"{count / 1e6:.1f} M ({eq / count:.2f}×)"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--all", action="store_true", help="the four longest clips")
    parser.add_argument("--parses", type=int, default=4, help="parses counted per process")
    args = parser.parse_args(argv)
    if not _callgrind.available():
        print("valgrind is not installed (apt-get install valgrind)", file=sys.stderr)
        return 1
    clip_dir = next((c for c in CANDIDATES if c.is_dir()), None)
    if clip_dir is None:
        print("no clips: tests/data is missing", file=sys.stderr)
        return 1
    names = LONGEST if args.all else LONGEST[:2]
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "child.py"
        script.write_text(CHILD.format(bench=str(HERE.parent)))
        print("| clip | eqapp | pybvh | loadtxt floor |")
        print("|---|---|---|---|")
        for name in names:
            path = clip_dir / f"{name}.bvh"
            counts = {
                lib: per_parse(script, path, lib, args.parses)
                for lib in ("eqapp", "pybvh", "loadtxt")
            }
            eq = counts["eqapp"]
            cells = [f"{eq / 1e6:.1f} M"] + [cell(counts[lib], eq) for lib in ("pybvh", "loadtxt")]
            print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
