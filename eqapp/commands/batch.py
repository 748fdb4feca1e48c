"""``eqapp batch RECIPE.json INPUTS... -o OUTDIR``: one recipe over a library of clips on Dask.

Exit status: 0 when every clip succeeded (or was already up to date), 1 when any failed,
2 for a bad recipe or bad arguments (one line, before any work starts).
"""

from __future__ import annotations

import argparse


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "batch",
        help="run a recipe over many clips (files, folders, globs) on Dask, with a report",
        description="Apply RECIPE.json to every clip of INPUTS: each input replaces the "
        "recipe's base clip (texture and blend sources stay as given). Outputs mirror the "
        "input tree under OUTDIR, with batch_report.csv/.json and a manifest for --resume.",
    )
    p.add_argument("recipe", metavar="RECIPE.json")
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="a .bvh file, a folder or a glob")
    p.add_argument("-o", "--output", required=True, metavar="OUTDIR", help="the output folder")
    p.add_argument(
        "--rectify",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="repair the feet (default: as the recipe says)",
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=_positive, metavar="N", help="local worker processes (default: cores)"
    )
    where.add_argument(
        "--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786"
    )
    p.add_argument(
        "--resume", action="store_true", help="skip outputs the manifest shows up to date"
    )
    p.add_argument("--dry-run", action="store_true", help="list what would run; write nothing")
    p.set_defaults(run=run)


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number ≥ 1, got {text!r}")
    return value


def run(args: argparse.Namespace) -> int:
    from ..batch.runner import run_batch

    report = run_batch(
        args.recipe,
        args.inputs,
        args.output,
        rectify=args.rectify,
        workers=args.workers,
        scheduler=args.scheduler,
        resume=args.resume,
        dry_run=args.dry_run,
        progress=None,
    )
    if args.dry_run:
        for clip in report.clips:
            print(f"{clip.status:<8} {clip.input} -> {clip.output}")
        print(f"{report.count('planned')} to run, {report.count('skipped')} up to date")
        return 0
    print(report.summary())
    return report.exit_code
