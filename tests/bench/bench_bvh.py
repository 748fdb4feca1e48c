"""BVH parsing and forward kinematics: eqapp against the Python BVH libraries on PyPI.

Run by hand (not collected by pytest):

    python tests/bench/bench_bvh.py            # the four longest clips
    python tests/bench/bench_bvh.py --all      # every clip in tests/data
    python tests/bench/bench_bvh.py --runs 9

Peers (pip install pybvh upc-pymotion bvh bvhio); a missing peer is shown as "absent",
one that raises on a file as "fails". Times are medians of --runs runs (the pure-Python
`bvh` package and bvhio are capped at 3 runs), taken round-robin after a warm-up call of
each. Ratios are eqapp / peer: below 1 is faster.

What is timed, so every library does the same work:
- parse: file on disk → numeric arrays in memory (the `bvh` package keeps strings, so its
  time includes the conversion of its frames to floats).
- fk: already-parsed data → global positions of every joint for every frame, Euler angle
  conversion included (eqapp's caches are cleared before each run). pybvh also places the
  End Sites; bvhio steps its pose frame by frame, as its API works.
- floor: np.loadtxt of the motion block alone (no hierarchy, no checks).
"""

from __future__ import annotations

import argparse
import gc
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

import eqapp

HERE = Path(__file__).resolve()
CANDIDATES = (HERE.parents[1] / "data",)
LONGEST = (
    "cmu_01_01_playground_forward_jumps",
    "cmu_01_14_playground_climb_jump_down",
    "optitrack_arena_louise_long",
    "perception_neuron_milad_idle",
)
SLOW_PEERS = {"bvh", "bvhio"}
PEERS = ("pybvh", "pymotion", "bvhio", "bvh")


class Absent(Exception):
    pass


# -- the libraries -------------------------------------------------------------------------


def eqapp_parse(path: Path):
    return eqapp.load_bvh(path)


def eqapp_fk(motion: eqapp.Motion) -> np.ndarray:
    motion._cache.clear()  # Euler → matrices again, then FK
    return motion.global_positions()


def pybvh_parse(path: Path):
    import pybvh

    return pybvh.read_bvh_file(path, world_up="+y", warn_on_world_up_disagreement=False)


def pybvh_fk(data) -> np.ndarray:
    from pybvh import frames_to_node_positions

    nodes = frames_to_node_positions(
        data, root_pos=data.root_pos, joint_angles=data.joint_angles, centered="world"
    )
    return nodes[:, data._non_end_site_indices()]


def pymotion_parse(path: Path):
    from pymotion.io.bvh import BVH

    bvh = BVH()
    bvh.load(str(path))
    return bvh


def pymotion_fk(data) -> np.ndarray:
    from pymotion.ops.skeleton_np import fk

    rots, pos, parents, _offsets, _, _ = data.get_data()  # Euler → quaternions
    # `pos` holds each joint's OFFSET with its position channels written over it.
    positions, _ = fk(rots, pos[:, 0], pos, parents)
    return positions


def bvhio_parse(path: Path):
    import bvhio

    return bvhio.readAsHierarchy(str(path))


def bvhio_fk(root) -> np.ndarray:
    layout = [joint for joint, _, _ in root.layout()]
    frames = root.getKeyframeRange()[1] + 1
    out = np.empty((frames, len(layout), 3))
    for f in range(frames):
        root.loadPose(f, recursive=True)
        for k, joint in enumerate(layout):
            out[f, k] = tuple(joint.PositionWorld)
    return out


def bvh_parse(path: Path):
    from bvh import Bvh

    mocap = Bvh(path.read_text())
    return np.array(mocap.frames, dtype=np.float64)


def floor_parse(path: Path) -> np.ndarray:
    with path.open("rb") as fh:
        for line in fh:
            if line.lstrip().startswith(b"Frame Time"):
                break
        return np.loadtxt(fh, ndmin=2)


PARSE = {"pybvh": pybvh_parse, "pymotion": pymotion_parse, "bvhio": bvhio_parse, "bvh": bvh_parse}
FK = {"pybvh": pybvh_fk, "pymotion": pymotion_fk, "bvhio": bvhio_fk}
MODULES = {"pybvh": "pybvh", "pymotion": "pymotion", "bvhio": "bvhio", "bvh": "bvh"}


# -- timing --------------------------------------------------------------------------------


def interleaved_medians(jobs: dict, runs: int) -> dict:
    """{key: (fn, n)} → {key: median ms}, timed round-robin after one warm-up call each, so
    that the machine's drift and noise fall on every library alike."""
    times: dict = {key: [] for key in jobs}
    for fn, _ in jobs.values():
        fn()
    for r in range(runs):
        for key, (fn, n) in jobs.items():
            if r < n:
                # One library's garbage (bvhio leaves millions of objects) is collected
                # before the next is timed, not on its clock.
                gc.collect()
                start = time.perf_counter()
                fn()
                times[key].append(time.perf_counter() - start)
    return {key: 1e3 * statistics.median(t) for key, t in times.items()}


def available(peer: str) -> bool:
    try:
        __import__(MODULES[peer])
    except ImportError:
        return False
    return True


def bench_file(path: Path, runs: int) -> dict:
    """{task: {library: ms | "fails" | "absent" | "n/a"}} plus the FK accuracy of each peer."""
    result: dict = {"parse": {}, "fk": {}, "error": {}}
    motion = eqapp_parse(path)
    reference = motion.global_positions()
    scale = float(np.abs(reference).max())
    jobs = {
        ("parse", "eqapp"): (lambda: eqapp_parse(path), runs),
        ("parse", "loadtxt"): (lambda: floor_parse(path), runs),
        ("fk", "eqapp"): (lambda: eqapp_fk(motion), runs),
    }
    for peer in PEERS:
        n = min(runs, 3) if peer in SLOW_PEERS else runs
        if not available(peer):
            result["parse"][peer] = result["fk"][peer] = "absent"
            continue
        try:
            data = PARSE[peer](path)
        except Exception as exc:  # a peer that cannot read the file
            result["parse"][peer] = result["fk"][peer] = "fails"
            result["error"][peer] = f"{type(exc).__name__}: {exc}"[:100]
            continue
        jobs[("parse", peer)] = (lambda p=peer: PARSE[p](path), n)
        if peer not in FK:
            result["fk"][peer] = "n/a"
            continue
        try:
            positions = FK[peer](data)
        except Exception as exc:
            result["fk"][peer] = "fails"
            result["error"][peer] = f"fk: {type(exc).__name__}: {exc}"[:100]
            continue
        jobs[("fk", peer)] = (lambda p=peer, d=data: FK[p](d), n)
        err = float(np.abs(np.asarray(positions) - reference).max()) / scale
        result["error"][peer] = f"max |Δ| vs eqapp = {err:.1e} × clip size"
    for (task, name), ms in interleaved_medians(jobs, runs).items():
        result[task][name] = ms
    return result


# -- report --------------------------------------------------------------------------------


def cell(ms, eq_ms: float | None = None) -> str:
    if isinstance(ms, str):
        return ms
    text = f"{ms:.1f} ms"
    if eq_ms is not None:
        text += f" ({eq_ms / ms:.2f}×)"
    return text


def fastest(times: dict) -> tuple[str, float] | None:
    numbers = {k: v for k, v in times.items() if k in PEERS and isinstance(v, float)}
    if not numbers:
        return None
    name = min(numbers, key=numbers.get)
    return name, numbers[name]


def report(results: dict[str, dict]) -> str:
    columns = ["eqapp", *PEERS, "loadtxt"]
    header = "| clip | task | " + " | ".join(columns) + " |"
    lines = [header, "|" + "---|" * (len(columns) + 2)]
    verdicts = []
    for name, result in results.items():
        for task, target in (("parse", 1.0), ("fk", 0.5)):
            times = result[task]
            eq = times["eqapp"]
            row = [cell(eq)]
            row += [cell(times.get(peer, "n/a"), eq) for peer in PEERS]
            row.append(cell(times["loadtxt"], eq) if task == "parse" else "")
            lines.append(f"| {name} | {task} | " + " | ".join(row) + " |")
            best = fastest(times)
            if best is not None:
                ratio = eq / best[1]
                ok = "met" if ratio <= target else "MISSED"
                verdicts.append(
                    f"{name} {task}: eqapp / fastest peer ({best[0]}) = {ratio:.2f}× "
                    f"(target ≤ {target:.1f}×): {ok}"
                )
    notes = [f"{n}: {p}: {e}" for n, r in results.items() for p, e in r["error"].items()]
    return "\n".join([*lines, "", "Targets:", *verdicts, "", "Peer notes:", *notes])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--all", action="store_true", help="every clip, not the four longest")
    parser.add_argument("--runs", type=int, default=7, help="runs per measurement (≥ 5)")
    parser.add_argument("--clips", type=Path, help="folder of .bvh files")
    args = parser.parse_args(argv)
    folder = args.clips or next((c for c in CANDIDATES if c.is_dir()), None)
    if folder is None:
        print("no clip folder found (shared/data/bvh beside the repository)", file=sys.stderr)
        return 2
    names = sorted(p.stem for p in folder.glob("*.bvh")) if args.all else LONGEST
    print(f"numpy {np.__version__}, Python {sys.version.split()[0]}, {args.runs} runs, {folder}")
    results = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name in names:
            path = folder / f"{name}.bvh"
            if not path.is_file():
                print(f"skipping {name}: not found", file=sys.stderr)
                continue
            print(f"  {name} …", file=sys.stderr, flush=True)
            results[name] = bench_file(path, max(args.runs, 5))
    print(report(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
