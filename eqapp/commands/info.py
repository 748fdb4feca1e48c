"""``eqapp info FILE.bvh [--json] [--unit U] [--up AXIS]``: describe a clip."""

from __future__ import annotations

import argparse

from ._common import dumps


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("info", help="describe a BVH file: skeleton, frames, units, warnings")
    p.add_argument("file", metavar="FILE.bvh")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--unit", choices=["cm", "m", "mm", "inch", "cmu"], help="override the unit guess"
    )
    p.add_argument(
        "--up",
        choices=[f"{sign}{axis}" for sign in ("", "-") for axis in "xyz"],
        help="override the up-axis guess (a downward axis as --up=-y)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..core.motion.bvh import load_bvh
    from ..core.motion.info import clip_info, format_info

    motion = load_bvh(args.file)
    info = clip_info(motion, unit=args.unit, up_axis=args.up)
    print(dumps(info) if args.json else format_info(info))
    return 0
