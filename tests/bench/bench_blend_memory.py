"""The window's blend at length: memory held and the time of a weight drag (issue #15).

Run by hand, each measurement in its own process (an earlier one's caches and freed pages
would count otherwise)::

    python tests/bench/bench_blend_memory.py                 # 30,000 frames, memory and drags
    python tests/bench/bench_blend_memory.py --frames 100000 --what memory
    PYTHONPATH=/tmp/wt_blend_old python tests/bench/bench_blend_memory.py   # another tree

Memory: a :class:`~eqapp.core.document.session.Session` (synchronous) opened on cmu_02_01_walk
tiled to F frames, then a blend of it with cmu_01_01 tiled to F frames added (warp None) and
one weight drag: what tracemalloc traces as held (numpy's arrays are traced) and the process's
RSS, each in units of one clip's channel matrix (F x C float64) and MB.

Drags: a :class:`~eqapp.core.edit.blend.BlendMix` of the two clips; the time of
``BlendMix.apply`` after a weight change (weights alternating between two rows that move every
band, and now and then back to the reference's own), the median and range of the repeats.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DATA = HERE.parent / "data"
REF, OTHER = "cmu_02_01_walk", "cmu_01_01_playground_forward_jumps"
ROWS = (
    {"A": [0.7, 0.3], "D4": [0.4, 0.6], "D3": [1.2, -0.2], "D2": [0.5, 0.5], "D1": [-0.3, 1.3]},
    {"A": [0.6, 0.4], "D4": [0.5, 0.5], "D3": [1.1, -0.1], "D2": [0.4, 0.6], "D1": [-0.2, 1.2]},
)


def _clips(n_frames: int):
    sys.path.insert(0, str(HERE.parent.parent))
    from eqapp.core.motion.bvh import load_bvh
    from tests.bench.bench_scale import tiled

    return tuple(tiled(load_bvh(DATA / f"{name}.bvh"), n_frames) for name in (REF, OTHER))


def _rss() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def memory(n_frames: int) -> dict:
    """Traced and RSS after opening the clip, adding the blend and one weight drag."""
    from eqapp.core.document import stack
    from eqapp.core.document.operations import BASE, Blend, Source
    from eqapp.core.document.session import Session

    ref, other = _clips(n_frames)
    unit = ref.channels.nbytes
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    session = Session(sync=True)
    session.set_state(session.with_clip(ref, None), saved=True)
    out = {"unit_mb": unit / 2**20}
    out["open"] = (tracemalloc.get_traced_memory()[0] - base, _rss())
    state = stack.with_source(session.state, Source("other", Path("other.bvh"), other))
    blend = Blend.of([BASE, "other"], {}, None)
    session.set_state(stack.with_operation(state, blend, at=None))
    out["blend"] = (tracemalloc.get_traced_memory()[0] - base, _rss())
    index = session.state.active
    for row in ROWS:
        op = session.state.operations[index]
        for band, values in row.items():
            op = op.with_row(band, values)
        session.set_state(stack.with_replaced(session.state, index, op))
    out["drag"] = (tracemalloc.get_traced_memory()[0] - base, _rss())
    _, out["peak"] = tracemalloc.get_traced_memory()
    out["peak"] -= base
    assert session.output is not None and session.output.n_frames == n_frames
    return out


def drags(n_frames: int, repeats: int) -> dict:
    """Seconds of BlendMix.apply after each weight change (the engine built first)."""
    from eqapp.core.edit.blend import BlendMix, check_blend_weights

    ref, other = _clips(n_frames)
    mix = BlendMix([ref, other], None)
    Ws = [check_blend_weights(row, mix.bands, 2) for row in ROWS]
    own = check_blend_weights({}, mix.bands, 2)
    mix.apply(Ws[1]).global_positions()  # the engine built, the first result made
    moves, back = [], []
    for k in range(repeats):
        W = own if k % 4 == 3 else Ws[k % 2]
        start = time.perf_counter()
        out = mix.apply(W)
        out.global_positions()  # what the window draws
        (back if k % 4 == 3 else moves).append(time.perf_counter() - start)
        del out
    return {"move": moves, "back": back}


def _child(args) -> None:
    if args.what == "memory":
        print(json.dumps(memory(args.frames)))
    else:
        print(json.dumps(drags(args.frames, args.repeats)))


def _run(what: str, frames: int, repeats: int) -> dict:
    cmd = [sys.executable, __file__, "--child", "--what", what, "--frames", str(frames)]
    cmd += ["--repeats", str(repeats)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def _report_memory(frames: int) -> None:
    m = _run("memory", frames, 0)
    unit = m["unit_mb"] * 2**20
    print(f"memory, {frames} frames (one clip's channels {m['unit_mb']:.1f} MB)")
    for step in ("open", "blend", "drag"):
        traced, rss = m[step]
        print(
            f"  {step:6s} traced {traced / unit:5.1f}x {traced / 2**20:7.0f} MB   "
            f"RSS {rss / unit:5.1f}x {rss / 2**20:7.0f} MB"
        )
    blend_only = m["drag"][0] - m["open"][0]
    print(f"  the blend alone (drag - open): traced {blend_only / unit:5.1f}x")
    print(f"  traced peak {m['peak'] / unit:5.1f}x {m['peak'] / 2**20:7.0f} MB")


def _report_drags(frames: int, repeats: int) -> None:
    d = _run("drags", frames, repeats)
    for kind in ("move", "back"):
        ms = np.array(d[kind]) * 1e3
        if ms.size:
            print(
                f"drag {frames} frames, {kind}: median {np.median(ms):7.1f} ms "
                f"[{ms.min():.1f}-{ms.max():.1f}] ({ms.size} runs)"
            )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, nargs="*", default=[30000])
    p.add_argument("--what", choices=("memory", "drags", "both"), default="both")
    p.add_argument("--repeats", type=int, default=12)
    p.add_argument("--child", action="store_true")
    args = p.parse_args()
    if args.child:
        args.frames = args.frames[0]
        _child(args)
        return
    print(f"load {os.getloadavg()[0]:.2f}")
    for frames in args.frames:
        if args.what in ("memory", "both"):
            _report_memory(frames)
        if args.what in ("drags", "both"):
            _report_drags(frames, args.repeats)
    print(f"load {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
