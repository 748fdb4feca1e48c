"""Optimize-mode rectify beside busy processes against its time without them (issue #15:
within 1.5x under a 2-process CPU load; it was 17x with OpenBLAS's two threads).

Run by hand: ``python tests/bench/bench_threads.py [--frames 10000] [--pairs 3]``.

cmu_01_01 tiled to ``--frames`` frames; each measurement is one child process timing
``rectify(mode="optimize")`` after a warm-up call on the same clip. Pairs alternate quiet and
loaded runs so the machine's drift falls on both; the load is ``--busy`` processes spinning
on numpy (single-threaded, as a render or another batch would be). On a machine that is
already busy the "quiet" runs are not quiet: look at the load printed with each pair.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_scale import CLIP, tiled

SPIN = """
import numpy as np
a = np.random.default_rng(0).random((300, 300))
while True:
    a = np.tanh(a @ a.T / 300.0)
"""

CHILD = """
import json, sys, time
from eqapp.core.feet.contacts import detect_contacts
from eqapp.core.feet.rectify import rectify
from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.motion.bvh import load_bvh
import numpy as np
motion = load_bvh(sys.argv[1])
eq = Equalizer(motion)
G = np.ones((len(eq.joint_names), len(eq.bands)))
G[:, 0] = 1.3
edited = eq.apply_matrix(G)
contacts = detect_contacts(motion)
rectify(edited, motion, contacts, mode="optimize")  # warm: imports, the reference's plan
start, cpu = time.perf_counter(), time.process_time()
rectify(edited, motion, contacts, mode="optimize")
print(json.dumps({"s": time.perf_counter() - start, "cpu": time.process_time() - cpu}))
"""


def _timed(path: Path) -> dict:
    """The measured call's wall clock ``s`` and its process's CPU time ``cpu`` (seconds)."""
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(path)], capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def _loaded(path: Path, busy: int) -> dict:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    spinners = [subprocess.Popen([sys.executable, "-c", SPIN], env=env) for _ in range(busy)]
    try:
        time.sleep(1.0)  # the spinners at full speed before the clock starts
        return _timed(path)
    finally:
        for p in spinners:
            p.kill()
            p.wait()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=10_000)
    parser.add_argument("--pairs", type=int, default=3)
    parser.add_argument("--busy", type=int, default=2)
    args = parser.parse_args()
    from eqapp.core.motion.bvh import load_bvh, save_bvh

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "tiled.bvh"
        save_bvh(tiled(load_bvh(CLIP), args.frames), path)
        quiet, loaded = [], []
        for k in range(args.pairs):
            load = os.getloadavg()[0]
            quiet.append(_timed(path))
            loaded.append(_loaded(path, args.busy))
            q, b = quiet[-1], loaded[-1]
            print(
                f"pair {k + 1}: quiet {q['s']:.2f} s, beside {args.busy} busy processes "
                f"{b['s']:.2f} s ({b['s'] / q['s']:.2f}x; CPU time {b['cpu'] / q['cpu']:.2f}x, "
                f"share of a core {b['cpu'] / b['s']:.2f}), load {load:.1f}"
            )
    _summary(args, quiet, loaded)


def _summary(args, quiet: list[dict], loaded: list[dict]) -> None:
    """Wall clock = CPU time / the share of a core the process got: the share is the
    scheduler's (2 cores over busy + 1 runnable processes: 2/3 beside two), the CPU time's
    growth is what the neighbours' cache and memory traffic cost the same work."""
    med = {
        key: (statistics.median(r[key] for r in quiet), statistics.median(r[key] for r in loaded))
        for key in ("s", "cpu")
    }
    (qs, bs), (qc, bc) = med["s"], med["cpu"]
    fair = min(1.0, (os.cpu_count() or 1) / (args.busy + 1))
    print(
        f"optimize rectify, {args.frames} frames: median quiet {qs:.2f} s, loaded {bs:.2f} s: "
        f"{bs / qs:.2f}x (target <= 1.5x); CPU time {bc / qc:.2f}x; a fair share of the cores "
        f"alone would give {1 / fair:.2f}x"
    )


if __name__ == "__main__":
    main()
