"""Rectify's cost per call in CPU instructions (callgrind): the same count on every run,
where wall-clock medians on a shared machine move by more than the differences looked for.

Run by hand (needs valgrind; not collected by pytest; a few minutes):

    python tests/bench/bench_rectify_instructions.py [--calls 8]

Each figure is one solve_rectify call on cmu_01_01 (2,752 frames x 31 joints), the edited
clip fresh from Equalizer.apply as the window hands it over, the reference's work cached
(the warm-up call makes it), BLAS on one thread as in the window; "window" is one slider move
of the window's document with rectify on (Session: apply + rectify + the shown frame's display
points, bench_rectify.session_timing). See _callgrind.py.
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

# the window's slider move with rectify on, as bench_rectify.session_timing makes it: the
# gains set, the equalizer's result rectified, the frame shown turned into display points
WINDOW = """
import sys
sys.path.insert(0, {core!r})
import _rectify_clips as clips
from eqapp.core.document.session import Session
from eqapp.core.threads import limit_process_threads

limit_process_threads()
n = int(sys.argv[2])
session = Session(sync=True)
session.set_state(session.load(clips.clip_dir() / "cmu_01_01_playground_forward_jumps.bvh"))
session.set_state(session.with_flags(rectify=True))
legs = [j for j in clips.gains_for(session.clip) if "Up" in j or "Hip" in j]
states = [session.with_gains(legs, "A", 1.2 + 0.003 * k) for k in range({most} + 1)]
for state in states[: n + 1]:
    session.set_state(state)
    session.result.points[session.frame]
assert session.result.rectified
"""

CASES = ("fast", "no-limits", "optimize", "window")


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
        window = Path(tmp) / "window.py"
        window.write_text(WINDOW.format(core=core, most=args.calls))
        for case in args.cases:
            count = _callgrind.per_call(window if case == "window" else script, [case], args.calls)
            shown = "failed" if count is None else f"{count / 1e6:.1f} M instructions per call"
            print(f"rectify {case:<10} {shown}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
