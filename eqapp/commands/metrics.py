"""``eqapp metrics FILE.bvh [--reference ORIGINAL.bvh] [--json]``: foot-contact quality."""

from __future__ import annotations

import argparse

from ._common import dumps

# (key, label, format) in the order the table prints them.
_ROWS = (
    ("slide_mean_cm", "foot slide, mean", "{:.3f} cm/frame"),
    ("slide_p95_cm", "foot slide, 95th pct", "{:.3f} cm/frame"),
    ("penetration_max_mm", "penetration, max", "{:.1f} mm"),
    ("penetration_mean_mm", "penetration, mean", "{:.2f} mm"),
    ("float_mean_mm", "contact float, mean", "{:.1f} mm"),
    ("skate_ratio", "skate ratio", "{:.3f}"),
    ("jitter_cm", "jitter (3rd difference)", "{:.3f} cm"),
    ("deviation_cm", "deviation from reference", "{:.2f} cm"),
    ("deviation_upper_cm", "  upper body", "{:.2f} cm"),
    ("deviation_legs_cm", "  legs", "{:.2f} cm"),
    ("root_height_change_cm", "root height change", "{:.2f} cm"),
    ("bone_length_change", "bone length change, max", "{:.2%}"),
    ("root_travel_cm", "root travel", "{:.1f} cm"),
    ("reference_root_travel_cm", "  reference root travel", "{:.1f} cm"),
    ("contact_frames", "contact foot-frames", "{:d}"),
    ("frames", "frames (at 30 fps)", "{:d}"),
)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "metrics", help="foot slide, penetration, float, skate, jitter and deviation (30 fps)"
    )
    p.add_argument("file", metavar="FILE.bvh")
    p.add_argument(
        "--reference",
        metavar="ORIGINAL.bvh",
        help="label contacts and the ground on this clip, and measure deviation from it",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..core.feet.metrics import foot_metrics
    from ..core.motion.bvh import load_bvh

    motion = load_bvh(args.file)
    reference = load_bvh(args.reference) if args.reference else None
    if reference is not None and reference.skeleton.names != motion.skeleton.names:
        raise ValueError(
            f"{args.reference}: the reference has a different skeleton from {args.file}"
        )
    values = foot_metrics(motion, reference=reference)
    if args.json:
        print(dumps({"file": args.file, "reference": args.reference, **values}))
    else:
        print(format_metrics(values))
    return 0


def format_metrics(values: dict) -> str:
    lines = []
    for key, label, fmt in _ROWS:
        if key in values:
            lines.append(f"{label:<28} {fmt.format(values[key])}")
    return "\n".join(lines)
