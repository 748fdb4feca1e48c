"""Benchmark: a gain change through Equalizer.apply + global_positions() (run by hand).

    python tests/bench/bench_equalizer.py [CLIP.bvh] [--runs N]
        [--scratch-runs N] [--construct-runs N]

Prints, in one run: building an Equalizer (decomposition, on a freshly loaded clip: the first
build and the median of several); median and p95 against the 8 ms budget of a one-joint
slider move and of a change of every joint's gains at once (the worst case: a "*" slider, a
preset, its undo); and the same for re-decomposing from scratch (a new Equalizer) on every
change, with the ratios against the cached paths.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from eqapp.core.edit.equalizer import Equalizer
from eqapp.core.motion.bvh import load_bvh
from eqapp.core.motion.motion import Motion

BUDGET_MS = 8.0
_DEFAULT = Path(__file__).resolve().parents[1] / "data"


def _clip() -> Path:
    folder = _DEFAULT
    return folder / "cmu_01_01_playground_forward_jumps.bvh"


def _slider_walk(eq: Equalizer, rng: np.random.Generator, steps: int) -> list[dict]:
    """Gains as a session builds them: each step moves one band slider of one joint (a third of
    the time a linked pair, as the window's left/right link does); earlier settings stay."""
    state: dict[str, dict[str, float]] = {}
    names = list(eq.joint_names)
    out = []
    for _ in range(steps):
        joints = list(rng.choice(names, size=2 if rng.random() < 1 / 3 else 1, replace=False))
        band = str(rng.choice(eq.bands))
        value = float(rng.uniform(0.0, 2.0))
        for j in joints:
            state.setdefault(str(j), {})[band] = value
        out.append({j: dict(row) for j, row in state.items()})
    return out


def _random_full(eq: Equalizer, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(0.0, 2.0, size=(len(eq.joint_names), len(eq.bands)))


def _time(fn, runs: int) -> np.ndarray:
    out = []
    for k in range(runs):
        start = time.perf_counter()
        fn(k)
        out.append(time.perf_counter() - start)
    return np.array(out) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("clip", nargs="?", type=Path, default=_clip())
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--scratch-runs", type=int, default=20)
    parser.add_argument("--construct-runs", type=int, default=10)
    args = parser.parse_args()
    motion = load_bvh(args.clip)
    rng = np.random.default_rng(0)

    def fresh() -> Motion:  # as just loaded: nothing derived cached yet
        return Motion(motion.skeleton, motion.frame_time, motion.channels, source=motion.source)

    clips = [fresh() for _ in range(args.construct_runs + 1)]
    start = time.perf_counter()
    eq = Equalizer(clips[0])
    first_ms = (time.perf_counter() - start) * 1e3
    construct = _time(lambda k: Equalizer(clips[k + 1]), args.construct_runs)
    eq = Equalizer(motion)
    gains = _slider_walk(eq, rng, max(args.runs, args.scratch_runs) + 1)
    eq.apply(gains[0]).global_positions()  # warm up
    gains = gains[1:]

    cached = _time(lambda k: eq.apply(gains[k]).global_positions(), args.runs)
    eq.apply({})
    G = [eq.gain_matrix(g) for g in gains]
    matrix = _time(lambda k: eq.apply_matrix(G[k]).global_positions(), args.runs)
    full = [_random_full(eq, rng) for _ in range(args.runs)]
    every = _time(lambda k: eq.apply_matrix(full[k]).global_positions(), args.runs)
    scratch = _time(
        lambda k: Equalizer(motion).apply(gains[k]).global_positions(), args.scratch_runs
    )

    print(
        f"clip: {args.clip.name}  ({motion.n_frames} frames, {motion.skeleton.n_joints} joints, "
        f"{eq.levels} levels, {len(eq.bands)} bands, {eq.band_arrays.shape[2]} signals)"
    )
    print(
        f"Equalizer() on a freshly loaded clip: first {first_ms:.1f} ms, median "
        f"{np.median(construct):.1f} ms, p95 {np.percentile(construct, 95):.1f} ms "
        f"({len(construct)} runs)"
    )
    print(f"{'path':44s} {'runs':>5s} {'median ms':>10s} {'p95 ms':>8s} {'budget':>8s}")
    rows = [
        ("slider move: eq.apply + global_positions()", cached),
        ("slider move: eq.apply_matrix + global_pos.", matrix),
        ("every joint's gains change (worst case)", every),
        ("new Equalizer per change + apply + g.p.", scratch),
    ]
    for name, t in rows:
        ok = "ok" if np.median(t) < BUDGET_MS else "OVER"
        print(f"{name:44s} {len(t):5d} {np.median(t):10.2f} {np.percentile(t, 95):8.2f} {ok:>8s}")
    print(
        f"re-decomposing on every change is {np.median(scratch) / np.median(cached):.1f}× slower "
        f"than a slider move through the cache and {np.median(scratch) / np.median(every):.1f}× "
        "slower than a change of every joint's gains (medians)"
    )


if __name__ == "__main__":
    main()
