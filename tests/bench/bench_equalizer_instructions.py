"""An equalizer move's cost in CPU instructions (callgrind): the same count on every run,
where wall-clock medians on a shared machine move by more than the differences looked for.

Run by hand (needs valgrind; not collected by pytest; a minute or two):

    python tests/bench/bench_equalizer_instructions.py [--calls 20] [one every]

Each figure is one ``Equalizer.apply_matrix(G).global_positions()`` on cmu_01_01 (2,752
frames x 31 joints), BLAS on one thread as in the window: "one" a drag of one joint's band
slider (the left thigh, index 2: it and its 3 descendants move), "every" every joint's gains
changed at once (random gains, a "*" slider or a preset); "window" that change as the window
makes it (the result's ``FramePoints`` and the frame shown: its End Sites placed, which read
the childless joints' world rotations). See _callgrind.py.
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
import numpy as np
from eqapp.core.document.display import FramePoints, estimate_ground
from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.motion.bvh import load_bvh
from eqapp.core.motion.units import guess_units
from eqapp.core.threads import limit_process_threads

limit_process_threads()
what, n = sys.argv[1], int(sys.argv[2])
motion = load_bvh({clip!r})
eq = Equalizer(motion)
shape = (len(eq.joint_names), len(eq.bands))
rng = np.random.default_rng(0)
# as many gain matrices made whatever n is: only the calls differ between the two runs
if what in ("every", "window"):
    gains = [rng.uniform(0.0, 2.0, size=shape) for _ in range({most} + 1)]
else:
    gains = [np.ones(shape) for _ in range({most} + 1)]
    for i, G in enumerate(gains):
        G[2, 0] = 1.2 + 0.01 * i
units = guess_units(motion)
ground = estimate_ground(motion, units)
for i in range(n + 1):
    result = eq.apply_matrix(gains[i])
    if what == "window":
        FramePoints(result, units, ground).frame(1000)
    else:
        result.global_positions()
"""

CASES = ("one", "every", "window")
CLIP = HERE.parents[1] / "data" / "cmu_01_01_playground_forward_jumps.bvh"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=20, help="calls counted per process")
    parser.add_argument("cases", nargs="*", metavar="CASE", help=f"of {', '.join(CASES)} (all)")
    args = parser.parse_args(argv)
    unknown = set(args.cases) - set(CASES)
    if unknown:
        parser.error(f"unknown cases {sorted(unknown)}; cases are {CASES}")
    if not _callgrind.available():
        print("valgrind not found")
        return 1
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "child.py"
        script.write_text(CHILD.format(clip=str(CLIP), most=args.calls))
        for case in args.cases or CASES:
            count = _callgrind.per_call(script, [case], args.calls)
            shown = "failed" if count is None else f"{count / 1e6:.2f} M instructions per call"
            print(f"equalizer {case:<6} {shown}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
