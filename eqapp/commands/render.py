"""``eqapp render FILE.bvh --frame N -o OUT.png [--size WxH] [--recipe R.json]``."""

from __future__ import annotations

import argparse
import re
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("render", help="draw one frame to a PNG on an offscreen OpenGL context")
    p.add_argument("file", metavar="FILE.bvh")
    p.add_argument("--frame", type=int, default=0, help="frame number, from 0 (default 0)")
    p.add_argument("-o", "--output", required=True, metavar="OUT.png")
    p.add_argument("--size", default="960x540", metavar="WxH", help="picture size (960x540)")
    p.add_argument(
        "--recipe",
        metavar="R.json",
        help="draw this recipe's result, with FILE as the ghost beside it",
    )
    p.add_argument(
        "--force", action="store_true", help="write OUT.png even if it is one of the inputs"
    )
    p.set_defaults(run=run)


def parse_size(text: str) -> tuple[int, int]:
    match = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", text)
    if not match:
        raise ValueError(f"--size: expected WIDTHxHEIGHT such as 960x540, got {text!r}")
    w, h = int(match.group(1)), int(match.group(2))
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise ValueError(f"--size: each side must be 16 to 8192 pixels, got {w}x{h}")
    return w, h


def run(args: argparse.Namespace) -> int:
    from ..core.document.display import display_points, estimate_ground, figure_of
    from ..core.motion.bvh import load_bvh
    from ..core.motion.units import guess_units
    from ..render import render_image, write_png
    from ..render.composition import stage

    size = parse_size(args.size)
    if not args.force:
        _refuse_inputs(args)
    original = load_bvh(args.file)
    if not 0 <= args.frame < original.n_frames:
        raise ValueError(
            f"--frame: {args.file} has frames 0 to {original.n_frames - 1}, not {args.frame}"
        )
    units = guess_units(original)
    ground = estimate_ground(_frames_of(original, _ground_sample(original.n_frames)), units)
    # only the frames drawn: the one asked for, and the first and last (the ghost's offset
    # follows the line of travel); a sub-clip's FK gives those frames' points exactly
    shown = [0, args.frame, original.n_frames - 1]
    base = display_points(_frames_of(original, shown), units, ground)
    edited = None
    if args.recipe:
        from ..core.document.recipe import run_recipe

        result = run_recipe(args.recipe)
        if result.skeleton.n_joints != original.skeleton.n_joints:
            raise ValueError(f"--recipe: its result has another skeleton than {args.file}")
        at = min(args.frame, result.n_frames - 1)
        edited = display_points(_frames_of(result, [at]), units, ground)
    figure = figure_of(original)
    skeletons = stage(1, figure.parents, base, edited, body=figure.body)
    image = render_image(skeletons, size=size)
    write_png(Path(args.output), image)
    print(f"wrote {args.output} ({size[0]}x{size[1]}, frame {args.frame})")
    return 0


#: Frames the ground estimate looks at, evenly spread: every frame of a clip up to this long.
GROUND_FRAMES = 4096


def _ground_sample(n_frames: int):
    """Frame numbers for the ground estimate: all of them, or GROUND_FRAMES evenly spread."""
    import numpy as np  # not at import time: building the CLI's parser stays light

    if n_frames <= GROUND_FRAMES:
        return np.arange(n_frames)
    return np.unique(np.linspace(0, n_frames - 1, GROUND_FRAMES).round().astype(np.intp))


def _frames_of(motion, frames):
    """The clip cut down to ``frames`` (a sequence of frame numbers, repeats allowed)."""
    import numpy as np

    return motion.with_channels(motion.channels[np.asarray(frames, dtype=np.intp)])


def _refuse_inputs(args: argparse.Namespace) -> None:
    from ..core.document.recipe import source_paths
    from ._common import refuse_overwrite

    inputs = {"the clip": args.file}
    if args.recipe:
        inputs["the recipe"] = args.recipe
        inputs.update({f"the source {p}": p for p in source_paths(args.recipe)})
    refuse_overwrite(args.output, inputs)
