"""Benchmark: each step's time and peak memory against the clip's length (run by hand).

    python tests/bench/bench_scale.py [--frames 1000,3000,...] [--rig-frames 600,3000,...]
        [--steps load,...] [--runs N]
    python tests/bench/bench_scale.py --memory 100000

Clips: cmu_01_01 (31 joints) tiled to 1k/3k/10k/30k/100k frames, its root's horizontal travel
(X and Z, the clip is Y-up) continued from tile to tile rather than jumping back; and a
165-joint rig built from the same real clip by adding 134 joints (two hands of five
three-joint fingers, a 44-joint face under the head, two twist joints under every other
joint), each driven by a real joint's channels scaled down, at 600/3k/10k frames.

Every (clip, step) runs in its own process (``--one``), so peak RSS is that step's pipeline
alone (the process's peak through load and the steps before it, then this one). Steps:

- ``load``: load_bvh; ``equalizer``: Equalizer(); ``move``: one joint's gain changed +
  global_positions() (median of ``--runs`` moves, each a real change, after one warm-up);
- ``all``: every joint's gains at once (apply_matrix, median); ``rectify``: rectify(mode="fast")
  of an edit with the reference's plan already cached (the window's path, median);
- ``measure``: what the window's contact editor does with each rectified result (live
  metrics and the contacts found on it), on a new result each run (median);
- ``save``: save_bvh of the edited clip.

``--memory N``: instead, the pipeline load → Equalizer → apply → rectify → save (and, for the
window's path, three more rectified moves) on the 31-joint clip tiled to N frames, in one
process each, with the RSS after each step and the peak so far, in channel-matrix units; the
window's path twice, the second time with the heap's free pages returned to the system after
each step (``release_free_memory``, as the window would when idle after a result); with the
peak RSS of a process that only imports the pipeline (a fixed cost, in MB) and the peak
without it. The edit is held only through its rectified result (the window's ``Result``, the
recipe's ``current``), and the batch path lets the equalizer go once applied, as
``recipe._run`` does (until the eighth round both stayed alive to the end: +1x in the batch
path for the equalizer's bands, +2.6x in the window path for the first edit); while a move
is computed the window path holds the result on screen as the window does (since the ninth
round): its display points, without its motion (``Result.let_go``). Then the
window's own document, ``Session(sync=True)``: what the window holds besides (the clip's
display points, each result's FramePoints), through opening the clip, rectify on and three
moves of every joint; and the same with each rectified result measured as the window's
contact editor does (``contact_edits.live_metrics`` and ``detected``, after each step).

Printed: a table per rig (ms, peak MB, peak / channel-matrix bytes), the log-log slope of each
step's time over the lengths (overall and from the second length up), the ratio of each time to
``load`` in the same row, and the machine's load average before and after the run. Nothing here
is asserted: run it by hand, read the ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[1] / "data"
CLIP = DATA / "cmu_01_01_playground_forward_jumps.bvh"
STEPS = ("load", "equalizer", "move", "all", "rectify", "measure", "save")
TRAVEL_AXES = ("Xposition", "Zposition")  # the clip is Y-up
MOVED_JOINT = 2  # LeftUpLeg on cmu_01_01: a leg's worth of descendants


# -- building the clips ------------------------------------------------------------------------


def tiled(motion, n_frames: int):
    """``motion`` repeated to ``n_frames``; the root's horizontal travel continues."""
    reps = -(-n_frames // motion.n_frames)
    ch = np.tile(motion.channels, (reps, 1))[:n_frames]
    sk = motion.skeleton
    step = motion.channels[-1] - motion.channels[0]
    tile = np.arange(n_frames) // motion.n_frames
    for name in TRAVEL_AXES:
        col = sk.channel_starts[0] + sk.channels[0].index(name)
        ch[:, col] += tile * step[col]
    return motion.with_channels(ch)


def big_rig(motion, n_frames: int):
    """A 165-joint clip: cmu_01_01's 31 joints plus 134 added ones (see the module doc)."""
    from eqapp.core.motion.motion import Motion
    from eqapp.core.motion.skeleton import EndSite, Skeleton

    base = tiled(motion, n_frames)
    sk = base.skeleton
    names = list(sk.names)
    extra = _extra_joints(names)  # (parent index, offset, driver joint, scale)
    children: dict[int, list] = {}
    for k, (parent, *_rest) in enumerate(extra):
        children.setdefault(parent, []).append(sk.n_joints + k)
    order = _depth_first(sk, children)
    new_index = {old: new for new, old in enumerate(order)}
    parents, offsets, chans, columns = [], [], [], []
    rot = ("Zrotation", "Yrotation", "Xrotation")
    for old in order:
        if old < sk.n_joints:
            p = int(sk.parents[old])
            parents.append(-1 if p < 0 else new_index[p])
            offsets.append(sk.offsets[old])
            chans.append(sk.channels[old])
            start = sk.channel_starts[old]
            columns.append(base.channels[:, start : start + len(sk.channels[old])])
        else:
            parent, offset, driver, scale = extra[old - sk.n_joints]
            parents.append(new_index[parent])
            offsets.append(offset)
            chans.append(rot)
            columns.append(base.channels[:, sk.rotation_columns[driver]] * scale)
    sites = [EndSite(new_index[s.parent], s.offset) for s in sk.end_sites]
    sites += [
        EndSite(new_index[sk.n_joints + k], (0.0, 0.3, 0.0))
        for k in range(len(extra))
        if sk.n_joints + k not in children
    ]
    names_out = [names[o] if o < sk.n_joints else f"x{o:03d}" for o in order]
    skeleton = Skeleton(
        tuple(names_out), np.array(parents), np.array(offsets), tuple(chans), tuple(sites)
    )
    return Motion(skeleton, base.frame_time, np.concatenate(columns, axis=1))


def _extra_joints(names: list[str]) -> list:
    """(parent, offset, driver, scale) of the 134 added joints; parents before children."""
    n = len(names)
    out: list = []

    def add(parent, offset, driver, scale):
        out.append((parent, offset, driver, scale))
        return n + len(out) - 1

    for hand in ("LeftHand", "RightHand"):
        h = names.index(hand)
        for finger in range(5):
            parent = h
            for seg in range(3):
                parent = add(parent, (0.2 * finger - 0.4, -0.5, 0.1), h, 0.6 - 0.15 * seg)
    head = names.index("Head")
    for k in range(44):
        add(head, (0.1 * (k % 11) - 0.5, 0.2 * (k // 11), 0.8), head, 0.1 + 0.01 * k)
    for j in range(1, n):
        if len(out) >= 134:
            break
        for seg in (1, 2):
            if len(out) < 134:
                add(j, (0.0, 0.1 * seg, 0.0), j, 0.3 * seg)
    assert len(out) == 134, len(out)
    return out


def _depth_first(sk, extra_children: dict[int, list]) -> list[int]:
    kids = {j: sk.children(j) for j in range(sk.n_joints)}
    for parent, added in extra_children.items():
        kids.setdefault(parent, []).extend(added)
    order: list[int] = []
    stack = [int(r) for r in np.flatnonzero(sk.parents < 0)[::-1]]
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(kids.get(j, [])))
    return order


# -- one measurement (a child process) ---------------------------------------------------------


def _median_ms(fn, runs: int) -> float:
    fn(-1)  # warm-up
    out = []
    for k in range(runs):
        start = time.perf_counter()
        fn(k)
        out.append(time.perf_counter() - start)
    return float(np.median(out) * 1e3)


def measure(path: Path, step: str, runs: int) -> dict:
    from eqapp.core.edit.equalizer import Equalizer
    from eqapp.core.feet.rectify import rectify
    from eqapp.core.motion.bvh import load_bvh, save_bvh

    if step == "imports":
        return {"ms": 0.0, "peak": _result(0.0, None)["peak"], "channels": 0}
    start = time.perf_counter()
    motion = load_bvh(path)
    ms = (time.perf_counter() - start) * 1e3
    if step == "load":
        return _result(ms, motion)
    start = time.perf_counter()
    eq = Equalizer(motion)
    ms = (time.perf_counter() - start) * 1e3
    if step == "equalizer":
        return _result(ms, motion)
    G = np.ones((len(eq.joint_names), len(eq.bands)))
    if step == "move":

        def move(k):
            G[MOVED_JOINT, 0] = 1.2 + 0.01 * k
            eq.apply_matrix(G).global_positions()

        return _result(_median_ms(move, runs), motion)
    rng = np.random.default_rng(0)
    if step == "all":
        ms = _median_ms(lambda k: eq.apply_matrix(rng.uniform(0.5, 1.5, G.shape)), runs)
        return _result(ms, motion)
    G[:, 0] = 1.3
    edited = eq.apply_matrix(G)
    if step == "rectify":
        contacts = _contacts(motion)  # detected once, as the window holds them
        rectify(edited, motion, contacts)  # the reference's plan, cached as the window has it

        def fix(k):
            G[:, 0] = 1.3 + 0.01 * k
            rectify(eq.apply_matrix(G), motion, contacts)

        return _result(_median_ms(fix, max(3, runs // 4)), motion)
    if step == "measure":
        return _result(_measure_ms(eq, motion, max(3, runs // 4)), motion)
    fixed = rectify(edited, motion)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        save_bvh(fixed, Path(tmp) / "out.bvh")
        ms = (time.perf_counter() - start) * 1e3
    return _result(ms, motion)


def _measure_ms(eq, motion, runs: int) -> float:
    """Median ms of the contact editor's measure (contact_edits.live_metrics and detected) of
    a rectified result, each run a new one (as the window measures each result once)."""
    from eqapp.core.document import contact_edits
    from eqapp.core.feet.rectify import rectify
    from eqapp.core.motion.units import guess_units

    contacts, units = _contacts(motion), guess_units(motion)
    G = np.ones((len(eq.joint_names), len(eq.bands)))
    out = []
    for k in range(runs + 1):  # the first a warm-up
        G[:, 0] = 1.3 + 0.01 * k
        fixed = rectify(eq.apply_matrix(G), motion, contacts)
        start = time.perf_counter()
        contact_edits.live_metrics(fixed, motion, contacts)
        contact_edits.detected(fixed, units)
        out.append(time.perf_counter() - start)
        del fixed
    return float(np.median(out[1:]) * 1e3)


def _contacts(motion):
    """The reference's contacts, detected once: rectify caches its reference-only plan by the
    identity of the reference and of these (new contacts per call would mean a new plan)."""
    from eqapp.core.feet.contacts import detect_contacts
    from eqapp.core.motion.roles import find_feet
    from eqapp.core.motion.units import guess_units

    return detect_contacts(motion, find_feet(motion), guess_units(motion))


def _rss_pair() -> tuple[int, int]:
    """Bytes: this process's (current, peak) RSS."""
    out = {}
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(("VmRSS:", "VmHWM:")):
                out[line[:5]] = int(line.split()[1]) * 1024
    return out["VmRSS"], out["VmHWM"]


def breakdown(path: Path, window: bool, trim: bool = False) -> list:
    """[(step, seconds, RSS after, peak so far)] through the whole pipeline in this process;
    ``trim``: the heap's free pages returned after each step (the session idle after a
    result: eqapp.core.memory.release_free_memory)."""
    from eqapp.core.document.display import FramePoints
    from eqapp.core.edit.equalizer import Equalizer
    from eqapp.core.feet.rectify import rectify
    from eqapp.core.memory import release_free_memory
    from eqapp.core.motion.bvh import load_bvh, save_bvh
    from eqapp.core.motion.units import guess_units

    rows, state = [], {}

    def step(name, fn, key=None):
        start = time.perf_counter()
        state[key or name] = fn()  # the window holds only its latest result
        if trim:
            release_free_memory()
        rows.append((name, time.perf_counter() - start, *_rss_pair()))

    step("load", lambda: load_bvh(path))
    motion = state["load"]
    step("equalizer", lambda: Equalizer(motion))
    eq = state["equalizer"]
    G = np.ones((len(eq.joint_names), len(eq.bands)))
    G[:, 0] = 1.3
    step("apply", lambda: eq.apply_matrix(G))
    if not window:  # a recipe lets its equalizer go once applied (recipe._run)
        del eq, state["equalizer"]
    contacts = _contacts(motion) if window else None  # the window detects them once
    # the edit is held only through its rectified result: the window's Result, the recipe's
    # ``current``
    step("rectify", lambda: rectify(state.pop("apply"), motion, contacts))
    if window:  # the window: each move rectified against the reference's cached plan
        units = guess_units(motion)
        for k in range(3):
            G[:, 0] = 1.31 + 0.01 * k
            # what the window keeps of the result on screen while the next is computed: its
            # points, every frame, without its motion (Session.recompute, Result.let_go)
            state["rectify"] = FramePoints(state["rectify"], units, detached=True)
            move = lambda: rectify(eq.apply_matrix(G), motion, contacts)  # noqa: E731
            step(f"move+rectify {k + 1}", move, "rectify")
    else:
        with tempfile.TemporaryDirectory() as tmp:
            step("save", lambda: save_bvh(state["rectify"], Path(tmp) / "out.bvh"))
    return [rows, motion.channels.nbytes]


def session_breakdown(path: Path, trim: bool = True, measure: bool = False) -> list:
    """[(step, seconds, RSS after, peak so far)] of the window's own document
    (``Session(sync=True)``, what the window holds: the clip's display points, the
    decomposition and its contacts, the shown Result with its FramePoints): open the clip
    (decompose, the first result), rectify on, then three moves of every joint's A gain. The
    heap's free pages are returned after each step, as the window's idle handler does.
    ``measure``: each rectified result measured as the window's contact editor does after it
    arrives (live metrics and the contacts found on it; on its own thread in the window,
    here after the step)."""
    from eqapp.core.document import contact_edits
    from eqapp.core.document.session import Session
    from eqapp.core.memory import release_free_memory

    session, rows = Session(sync=True), []

    def step(name, state_of):
        start = time.perf_counter()
        session.set_state(state_of())
        s = session
        if measure and s.state.rectify and s.contacts is not None and s.output is not None:
            contact_edits.live_metrics(s.output, s.clip, s.contacts)
            contact_edits.detected(s.output, s.units)
        if trim:
            release_free_memory()
        rows.append((name, time.perf_counter() - start, *_rss_pair()))

    step("open (decompose)", lambda: session.load(path))
    channels = session.clip.channels.nbytes
    step("rectify on", lambda: session.with_flags(rectify=True))
    band = session.bands[0]
    for k in range(3):
        gains = {name: {band: 1.31 + 0.01 * k} for name in session.clip.skeleton.names}
        step(f"move {k + 1}", lambda gains=gains: session.with_all_gains(gains))
    assert session.result is not None and session.result.rectified
    return [rows, channels]


def _print_breakdown(n_frames: int) -> None:
    bare = _run_child(CLIP, "imports", 1)["peak"]  # numpy, scipy, the pipeline's modules
    with tempfile.TemporaryDirectory() as tmp:
        path = _build(Path(tmp), "cmu31", n_frames)
        for mode in ("batch", "window", "window-trim", "session", "session+metrics"):
            cmd = [sys.executable, __file__, "--one", str(path), mode]
            done = subprocess.run(cmd, capture_output=True, text=True, check=True)
            rows, channels = json.loads(done.stdout.strip().splitlines()[-1])
            title = {
                "batch": "load + Equalizer + apply + rectify + save",
                "window": "window path",
                "window-trim": "window path, the heap's free pages returned after each step",
                "session": "the window's Session (sync), free pages returned after each step",
                "session+metrics": "the same, each rectified result measured as the contact "
                "editor does",
            }[mode]
            print(f"\n{n_frames} frames x 31 joints, {title} (channels {channels / 2**20:.0f} MB)")
            for name, seconds, rss, peak in rows:
                print(
                    f"  {name:>16}: {seconds:6.1f} s, RSS {rss / 2**20:6.0f} MB "
                    f"({rss / channels:4.1f}x), peak so far {peak / 2**20:6.0f} MB "
                    f"({peak / channels:4.1f}x)"
                )
            # the imports are a fixed cost (they do not grow with the clip): in MiB, and the
            # peak without them, so the multiple of the channels is read both ways
            peak = max(row[3] for row in rows)
            print(
                f"  a process that only imports the pipeline: {bare / 2**20:.0f} MB "
                f"({bare / channels:.2f}x); the peak without it {(peak - bare) / 2**20:.0f} MB "
                f"({(peak - bare) / channels:.1f}x)"
            )


def _peak_rss() -> int:
    """Bytes: this process's peak RSS. VmHWM, not ru_maxrss: Linux carries the parent's
    ru_maxrss into a child across fork and exec, so a big driver would inflate every child."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # KiB on Linux


def _result(ms: float, motion) -> dict:
    peak = _peak_rss()
    return {"ms": ms, "peak": peak, "channels": 0 if motion is None else motion.channels.nbytes}


def _ratios(lengths, steps, after: dict, before: dict) -> None:
    print("  after / before (time, peak RSS), measured interleaved in this run:")
    for n in lengths:
        cells = []
        for s in steps:
            a, b = after[n, s], before[n, s]
            if "error" in a or "error" in b:
                cells.append(f"{s} error")
                continue
            cells.append(f"{s} {a['ms'] / b['ms']:.2f}/{a['peak'] / b['peak']:.2f}")
        print(f"  {n:>8}: " + ", ".join(cells))


# -- the driver --------------------------------------------------------------------------------


def _run_child(path: Path, step: str, runs: int, tree: str | None = None) -> dict:
    cmd = [sys.executable, __file__, "--one", str(path), step, "--runs", str(runs)]
    env = dict(os.environ)
    if tree:  # another checkout's eqapp first on the path (the "before" of a change)
        env["PYTHONPATH"] = os.pathsep.join([tree, env.get("PYTHONPATH", "")])
    done = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env)
    if done.returncode:
        return {"error": done.stderr.strip().splitlines()[-1] if done.stderr else "failed"}
    return json.loads(done.stdout.strip().splitlines()[-1])


def _slope(xs, ys) -> float:
    ok = [(x, y) for x, y in zip(xs, ys, strict=True) if y and y > 0]
    if len(ok) < 2:
        return float("nan")
    lx, ly = np.log([x for x, _ in ok]), np.log([y for _, y in ok])
    return float(np.polyfit(lx, ly, 1)[0])


def _table(title: str, lengths: list[int], steps: list[str], results: dict) -> None:
    print(f"\n{title}")
    print(f"{'frames':>8} " + " ".join(f"{s:>22}" for s in steps))
    for n in lengths:
        cells = []
        for s in steps:
            r = results[n, s]
            if "error" in r:
                cells.append(f"{'error':>22}")
                continue
            ratio = r["peak"] / r["channels"]
            cells.append(f"{r['ms']:9.1f}ms {r['peak'] / 2**20:5.0f}MB {ratio:4.0f}x")
        print(f"{n:>8} " + " ".join(cells))
    print("  cells: median ms, peak RSS of the process, peak / channel-matrix bytes")
    for label, sub in (("slope (all lengths)", lengths), ("slope (2nd length up)", lengths[1:])):
        slopes = [_slope(sub, [results[n, s].get("ms") for n in sub]) for s in steps]
        print(
            f"  {label:>22}: "
            + ", ".join(f"{s} {v:.2f}" for s, v in zip(steps, slopes, strict=True))
        )
    for n in lengths:
        load = results[n, "load"].get("ms") if "load" in steps else None
        if load:
            rel = ", ".join(
                f"{s} {results[n, s].get('ms', float('nan')) / load:.2f}" for s in steps
            )
            print(f"  {n:>8} frames, time / load: {rel}")


def _build(folder: Path, rig: str, n: int) -> Path:
    from eqapp.core.motion.bvh import load_bvh, save_bvh

    path = folder / f"{rig}_{n}.bvh"
    clip = load_bvh(CLIP)
    save_bvh(tiled(clip, n) if rig == "cmu31" else big_rig(clip, n), path)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--one", nargs=2, metavar=("CLIP", "STEP"), help=argparse.SUPPRESS)
    parser.add_argument("--frames", default="1000,3000,10000,30000,100000")
    parser.add_argument("--rig-frames", default="600,3000,10000")
    parser.add_argument("--steps", default=",".join(STEPS))
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--memory", type=int, metavar="N", help="the peak's breakdown at N frames")
    parser.add_argument(
        "--before", metavar="TREE", help="also run each measurement on this checkout; print ratios"
    )
    args = parser.parse_args()
    if args.one and args.one[1] in ("session", "session+metrics"):
        metrics = args.one[1] == "session+metrics"
        print(json.dumps(session_breakdown(Path(args.one[0]), measure=metrics)))
        return
    if args.one and args.one[1] in ("batch", "window", "window-trim"):
        mode = args.one[1]
        print(json.dumps(breakdown(Path(args.one[0]), mode != "batch", mode == "window-trim")))
        return
    if args.one:
        print(json.dumps(measure(Path(args.one[0]), args.one[1], args.runs)))
        return
    if args.memory:
        _print_breakdown(args.memory)
        return
    steps = args.steps.split(",")
    print(f"load average before: {os.getloadavg()}, {os.cpu_count()} cores")
    bare = _run_child(CLIP, "imports", args.runs)
    print(f"a process that only imports: peak {bare['peak'] / 2**20:.0f} MB (in every peak below)")
    with tempfile.TemporaryDirectory() as tmp:
        for rig, text in (("cmu31", args.frames), ("rig165", args.rig_frames)):
            lengths = [int(v) for v in text.split(",") if v]
            if not lengths:
                continue
            results, before = {}, {}
            for n in lengths:
                path = _build(Path(tmp), rig, n)
                for s in steps:
                    results[n, s] = _run_child(path, s, args.runs)
                    if args.before:
                        before[n, s] = _run_child(path, s, args.runs, args.before)
                    print(f"  {rig} {n} {s}: {results[n, s]}", file=sys.stderr, flush=True)
            title = "31 joints (cmu_01_01 tiled)" if rig == "cmu31" else "165 joints (built)"
            _table(title, lengths, steps, results)
            if args.before:
                _table(f"{title}, before ({args.before})", lengths, steps, before)
                _ratios(lengths, steps, results, before)
    print(f"\nload average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
