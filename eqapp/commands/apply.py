"""``eqapp apply RECIPE.json -o OUT.bvh``: run an edit recipe headless and save the result."""

from __future__ import annotations

import argparse


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "apply",
        help="run an edit recipe headless (rectification included when enabled) and save BVH",
    )
    parser.add_argument("recipe", metavar="RECIPE.json")
    parser.add_argument(
        "-o", "--output", required=True, metavar="OUT.bvh", help="where to write the edited clip"
    )
    parser.add_argument(
        "--force", action="store_true", help="write OUT.bvh even if it is one of the inputs"
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import sys
    import warnings

    from ..core.document.recipe import run_recipe, source_paths
    from ..core.document.sources import SourceChangedWarning
    from ..core.motion.bvh import save_bvh
    from ._common import refuse_overwrite

    if not args.force:
        inputs = {"the recipe": args.recipe}
        inputs.update({f"the source {p}": p for p in source_paths(args.recipe)})
        refuse_overwrite(args.output, inputs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SourceChangedWarning)
        motion = run_recipe(args.recipe)
    for w in caught:  # one line each on stderr, as every other message of the CLI
        print(f"eqapp: warning: {w.message}", file=sys.stderr)
    save_bvh(motion, args.output)
    print(f"wrote {args.output}: {motion.n_frames} frames at {motion.fps:.4g} fps")
    return 0
