"""Batch throughput: a shell loop of `eqapp apply` against `eqapp batch` with 1 and 2 workers.

Run by hand: ``python tests/bench/bench_batch.py [--copies N] [--rectify]``.

The 10 clips of tests/data, each copied N times (default 2), get one recipe (every joint's
"A" band × 1.2 and "D1" × 1.5; foot repair with --rectify). Measured in one run:

- shell: ``for f in ...; do eqapp apply recipe_f.json -o out/f; done`` (one process per clip);
- batch, end to end: ``eqapp batch RECIPE LIB -o OUT --workers K``, process start, cluster
  start and report included, as a user sees it;
- batch, steady: the same on a LocalCluster that is already up and has run two clips, i.e.
  the rate a long library settles at (best of --rounds runs, alternating 1 and 2 workers).

It prints clips per second, the ratios the design asks for (2 workers >= 1.6x one; batch >=
5x the shell loop) and an estimate for a 2,500-clip library (startup + clips / steady rate).
Each row also gives the CPU seconds of every process involved (children's rusage; the
workers' and the client's process time for the steady runs): on a machine other jobs load,
wall-clock ratios are the machine's, CPU per clip is the work's.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"
EQAPP = [str(Path(sys.executable).with_name("eqapp"))]  # the console script a user runs
LIBRARY_SIZE = 2500


def make_recipe(base: Path, rectify: bool) -> dict:
    return {
        "eqapp_recipe": 1,
        "sources": {"clip": {"path": str(base)}},
        "base": "clip",
        "operations": [{"op": "equalize", "gains": {"*": {"A": 1.2, "D1": 1.5}}}],
        "rectify": {"enabled": rectify},
    }


def make_library(root: Path, copies: int) -> list[Path]:
    clips = []
    for i in range(copies):
        for src in sorted(DATA.glob("*.bvh")):
            dst = root / "lib" / f"copy{i}" / src.name
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(src, dst)
            clips.append(dst)
    return clips


class Run(NamedTuple):
    """Wall-clock seconds and CPU seconds (every process involved) of one measurement."""

    wall: float
    cpu: float


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _timed_subprocess(cmd: list[str]) -> Run:
    cpu, start = _children_cpu(), time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    run = Run(time.perf_counter() - start, _children_cpu() - cpu)
    if done.returncode != 0:
        sys.exit(f"{cmd[:2]} failed:\n{done.stdout}\n{done.stderr}")
    return run


def shell_loop(root: Path, clips: list[Path], rectify: bool) -> Run:
    """A shell loop of `eqapp apply`, one recipe file per clip (made untimed)."""
    lines = []
    (root / "shell").mkdir()
    for n, clip in enumerate(clips):
        recipe = root / "recipes" / f"{n}.json"
        recipe.parent.mkdir(parents=True, exist_ok=True)
        recipe.write_text(json.dumps(make_recipe(clip, rectify)))
        lines.append(f"{EQAPP[0]} apply {recipe} -o {root / 'shell' / f'{n}.bvh'} >/dev/null")
    script = root / "loop.sh"
    script.write_text("set -e\n" + "\n".join(lines) + "\n")
    return _timed_subprocess(["sh", str(script)])


def batch_end_to_end(root: Path, recipe: Path, workers: int) -> Run:
    out = root / f"e2e{workers}"
    cmd = [*EQAPP, "batch", str(recipe), str(root / "lib"), "-o", str(out)]
    return _timed_subprocess([*cmd, "--workers", str(workers)])


def batch_steady(root: Path, recipe: Path, clips: list[Path], workers: int) -> tuple[float, Run]:
    """(seconds to start the cluster and run two warm-up clips, the library's Run with the
    client's and every worker's CPU)."""
    from distributed import Client, LocalCluster

    import eqapp
    from eqapp.batch.runner import LOCAL_ANY_PORT
    from eqapp.core.threads import SINGLE_THREAD_ENV

    start = time.perf_counter()
    with (
        LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            host="127.0.0.1",
            dashboard_address=LOCAL_ANY_PORT,
            env=SINGLE_THREAD_ENV,
        ) as cluster,
        Client(cluster) as client,
    ):
        eqapp.batch(recipe, clips[:2], root / f"warm{workers}", client=client)
        warm = time.perf_counter() - start
        cpu = time.process_time() + sum(client.run(time.process_time).values())
        start = time.perf_counter()
        report = eqapp.batch(recipe, [root / "lib"], root / f"steady{workers}", client=client)
        wall = time.perf_counter() - start
        cpu = time.process_time() + sum(client.run(time.process_time).values()) - cpu
    if not report.ok:
        sys.exit(report.summary())
    return warm, Run(wall, cpu)


def _measure(root: Path, recipe: Path, clips: list[Path], args) -> tuple[dict, dict]:
    rows = {"shell loop of eqapp apply": shell_loop(root, clips, args.rectify)}
    for k in (1, 2):
        rows[f"eqapp batch --workers {k}, end to end"] = batch_end_to_end(root, recipe, k)
    # steady runs alternate 1, 2, 1, 2 workers and keep each one's best, so that the
    # other jobs on a shared machine weigh on both alike
    steady: dict[int, tuple[float, Run]] = {}
    for k in (1, 2) * args.rounds:
        warm, run = batch_steady(root, recipe, clips, k)
        if k not in steady or run.wall < steady[k][1].wall:
            steady[k] = (warm, run)
    for k in (1, 2):
        rows[f"batch, {k} worker{'s' if k > 1 else ''}, steady"] = steady[k][1]
    return rows, steady


def _report(n: int, rows: dict, steady: dict) -> None:
    print(f"\n{'run':<38}{'wall s':>8}{'clips/s':>9}{'CPU s':>8}{'clips/CPU-s':>13}")
    for label, run in rows.items():
        print(f"{label:<38}{run.wall:>8.2f}{n / run.wall:>9.2f}{run.cpu:>8.2f}{n / run.cpu:>13.2f}")
    shell = rows["shell loop of eqapp apply"]
    one, two = steady[1][1], steady[2][1]
    e2e = rows["eqapp batch --workers 2, end to end"]
    print("\nratios, wall clock (target)")
    print(f"  2 workers / 1 worker, steady        {one.wall / two.wall:5.2f}x  (>= 1.6)")
    print(f"  batch, 2 workers, steady / shell    {shell.wall / two.wall:5.2f}x  (>= 5)")
    print(f"  batch, 2 workers, end to end / shell {shell.wall / e2e.wall:5.2f}x")
    print("ratios, CPU seconds per clip (what the work costs, whatever else the machine runs)")
    print(f"  shell / batch steady, 2 workers     {shell.cpu / two.cpu:5.2f}x")
    print(f"  CPU of 2 workers / CPU of 1 worker  {two.cpu / one.cpu:5.2f}x  (1 = no overhead)")
    print(f"\nestimate for {LIBRARY_SIZE} clips like these (startup + clips at the steady rate)")
    print(f"  shell loop        {LIBRARY_SIZE * shell.wall / n / 60:7.1f} min")
    for k in (1, 2):
        warm, run = steady[k]
        minutes = (warm + LIBRARY_SIZE * run.wall / n) / 60
        print(f"  batch, {k} worker{'s' if k > 1 else ' '}  {minutes:7.1f} min")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--copies", type=int, default=2, help="copies of the 10 clips (default 2)")
    ap.add_argument("--rectify", action="store_true", help="repair the feet too")
    ap.add_argument("--rounds", type=int, default=2, help="steady runs per worker count")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_batch_") as tmp:
        root = Path(tmp)
        clips = make_library(root, args.copies)
        recipe = root / "recipe.json"
        recipe.write_text(json.dumps(make_recipe(clips[0], args.rectify)))
        n = len(clips)
        print(
            f"{n} clips ({args.copies} x the {n // args.copies} of tests/data), "
            f"rectify {'on' if args.rectify else 'off'}, {os.cpu_count()} cores, "
            f"load {os.getloadavg()[0]:.1f}"
        )
        rows, steady = _measure(root, recipe, clips, args)
        print(f"load at the end {os.getloadavg()[0]:.1f}")
        _report(n, rows, steady)


if __name__ == "__main__":
    main()
