"""Rectify's cost per call in CPU instructions (callgrind): the same count on every run,
where wall-clock medians on a shared machine move by more than the differences looked for.

Run by hand (needs valgrind; not collected by pytest; a few minutes):

    python tests/bench/bench_rectify_instructions.py [--calls 8]

Each figure is one solve_rectify call on cmu_01_01 (2,752 frames x 31 joints), the edited
clip fresh from Equalizer.apply as the window hands it over, the reference's work cached
(the warm-up call makes it), BLAS on one thread as in the window. See _callgrind.py.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve()
sys.path.insert(0, str(HERE.parent))

import _callgrind  # noqa: E402

CHILD = """
import sys
sys.path.insert(0, {core!r})
import _rectify_clips as clips
import eqapp
from eqapp.core.feet.contacts import detect_contacts
from eqapp.core.feet.rectify import solve_rectify
from eqapp.core.threads import limit_process_threads

limit_process_threads()
what, n = sys.argv[1], int(sys.argv[2])
motion = clips.load("cmu_01_01_playground_forward_jumps")
contacts = detect_contacts(motion)
eq = eqapp.Equalizer(motion)
gains = clips.gains_for(motion)
# as many edits made whatever n is: only the rectify calls differ between the two runs
edits = [eq.apply({{j: {{"A": 1.5 + 0.001 * i}} for j in gains}}) for i in range({most} + 1)]
kw = {{"fast": {{}}, "no-limits": {{"limits": False}}, "optimize": {{"mode": "optimize"}}}}[what]
for i in range(n + 1):
    solve_rectify(edits[i], motion, contacts, **kw)
"""

CASES = ("fast", "no-limits", "optimize")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=8, help="calls counted per process")
    parser.add_argument("cases", nargs="*", default=list(CASES), choices=CASES)
    args = parser.parse_args(argv)
    if not _callgrind.available():
        print("valgrind not found")
        return 1
    core = str(HERE.parents[1] / "core")
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "child.py"
        script.write_text(CHILD.format(core=core, most=args.calls))
        for case in args.cases:
            count = _callgrind.per_call(script, [case], args.calls)
            shown = "failed" if count is None else f"{count / 1e6:.1f} M instructions per call"
            print(f"rectify {case:<10} {shown}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
