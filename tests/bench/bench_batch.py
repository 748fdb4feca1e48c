"""Batch throughput: a shell loop of `eqapp apply` against `eqapp batch` with 1 and 2 workers.

Run by hand: ``python tests/bench/bench_batch.py [--copies N] [--rectify]``.

The 10 clips of tests/data, each copied N times (default 2), get one recipe (every joint's
"A" band × 1.2 and "D1" × 1.5; foot repair with --rectify). Measured in one run:

- shell: ``for f in ...; do eqapp apply recipe_f.json -o out/f; done`` (one process per clip);
- batch, end to end: ``eqapp batch RECIPE LIB -o OUT --workers K``, process start, cluster
  start and report included, as a user sees it;
- batch, steady: the same on a LocalCluster that is already up and has run two clips, i.e.
  the rate a long library settles at.

It prints clips per second, the ratios the design asks for (2 workers >= 1.6x one; batch >=
5x the shell loop) and an estimate for a 2,500-clip library (startup + clips / steady rate).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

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


def shell_loop(root: Path, clips: list[Path], rectify: bool) -> float:
    """Seconds for a shell loop of `eqapp apply`, one recipe file per clip (made untimed)."""
    lines = []
    for n, clip in enumerate(clips):
        recipe = root / "recipes" / f"{n}.json"
        recipe.parent.mkdir(parents=True, exist_ok=True)
        recipe.write_text(json.dumps(make_recipe(clip, rectify)))
        lines.append(
            f"{' '.join(EQAPP)} apply {recipe} -o {root / 'shell' / f'{n}.bvh'} >/dev/null"
        )
    (root / "shell").mkdir()
    script = root / "loop.sh"
    script.write_text("set -e\n" + "\n".join(lines) + "\n")
    start = time.perf_counter()
    subprocess.run(["sh", str(script)], check=True)
    return time.perf_counter() - start


def batch_end_to_end(root: Path, recipe: Path, workers: int) -> float:
    out = root / f"e2e{workers}"
    cmd = [*EQAPP, "batch", str(recipe), str(root / "lib"), "-o", str(out)]
    start = time.perf_counter()
    done = subprocess.run([*cmd, "--workers", str(workers)], capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        sys.exit(f"batch failed:\n{done.stdout}\n{done.stderr}")
    return seconds


def batch_steady(root: Path, recipe: Path, clips: list[Path], workers: int) -> tuple[float, float]:
    """(seconds to start the cluster and run two warm-up clips, seconds for the library)."""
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
        start = time.perf_counter()
        report = eqapp.batch(recipe, [root / "lib"], root / f"steady{workers}", client=client)
        seconds = time.perf_counter() - start
    if not report.ok:
        sys.exit(report.summary())
    return warm, seconds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--copies", type=int, default=2, help="copies of the 10 clips (default 2)")
    ap.add_argument("--rectify", action="store_true", help="repair the feet too")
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
        shell = shell_loop(root, clips, args.rectify)
        rows = {"shell loop of eqapp apply": shell}
        steady = {}
        for k in (1, 2):
            rows[f"eqapp batch --workers {k} (end to end)"] = batch_end_to_end(root, recipe, k)
            warm, seconds = batch_steady(root, recipe, clips, k)
            rows[f"batch, {k} worker(s), steady"] = seconds
            steady[k] = (warm, seconds)
        print(f"\n{'run':<40}{'seconds':>9}{'clips/s':>9}")
        for label, seconds in rows.items():
            print(f"{label:<40}{seconds:>9.2f}{n / seconds:>9.2f}")
        e2e = {k: rows[f"eqapp batch --workers {k} (end to end)"] for k in (1, 2)}
        print("\nratios (target)")
        print(f"  2 workers / 1 worker, steady      {steady[1][1] / steady[2][1]:5.2f}x  (>= 1.6)")
        print(f"  2 workers / 1 worker, end to end  {e2e[1] / e2e[2]:5.2f}x")
        print(f"  batch 2 workers / shell, steady   {shell / steady[2][1]:5.2f}x  (>= 5)")
        print(f"  batch 2 workers / shell, e2e      {shell / e2e[2]:5.2f}x")
        print(f"\nestimate for {LIBRARY_SIZE} clips like these")
        print(f"  shell loop      {LIBRARY_SIZE * shell / n / 60:7.1f} min")
        for k in (1, 2):
            warm, seconds = steady[k]
            est = warm + LIBRARY_SIZE * seconds / n
            print(f"  batch, {k} worker{'s' if k > 1 else ' '} {est / 60:7.1f} min")


if __name__ == "__main__":
    main()
