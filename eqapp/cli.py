"""The command line: ``eqapp [FILE]`` opens the window; subcommands run headless.

Every user error (a bad file, recipe or argument) prints one line to stderr and exits with
status 2; nothing prints a traceback at the user.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence

EXIT_USAGE = 2


class UserError(Exception):
    """An error whose message is for the user as it stands."""


def _info(args: argparse.Namespace) -> int:
    from .core.bvh import load_bvh
    from .core.info import clip_info, format_info

    motion = load_bvh(args.file)
    info = clip_info(motion, unit=args.unit, up_axis=args.up)
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        print(format_info(info))
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="eqapp",
        description="A motion equalizer for animators. With no command, open the window "
        "(on FILE.bvh or RECIPE.json, or the bundled sample walk).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    info = sub.add_parser("info", help="describe a BVH file: skeleton, frames, units, warnings")
    info.add_argument("file", metavar="FILE.bvh")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.add_argument(
        "--unit", choices=["cm", "m", "mm", "inch", "cmu"], help="override the unit guess"
    )
    info.add_argument("--up", choices=["y", "z"], help="override the up-axis guess")
    info.set_defaults(run=_info)
    for register in _EXTRA_COMMANDS:
        register(sub)
    return parser


#: Other modules add subcommands here (apply, metrics, render) without this file knowing them.
_EXTRA_COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = []


def _load_extra_commands() -> None:
    from . import commands  # noqa: F401  (registers apply, metrics, render)


def _open_window(argv: Sequence[str]) -> int:
    from .app import main as app_main

    return app_main(list(argv))


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    _load_extra_commands()
    parser = _parser()
    commands = set(parser._subparsers._group_actions[0].choices)  # type: ignore[union-attr]
    if not argv or (argv[0] not in commands and not argv[0].startswith("-")):
        return _guarded(lambda: _open_window(argv))
    args = parser.parse_args(argv)
    if getattr(args, "run", None) is None:
        parser.print_help()
        return 0
    return _guarded(lambda: args.run(args))


def _guarded(run: Callable[[], int]) -> int:
    try:
        return run()
    except (UserError, ValueError, OSError) as exc:
        # BVHError and RecipeError are ValueErrors whose messages name file, line and key.
        print(f"eqapp: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130


def _one_line(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    if isinstance(exc, OSError) and exc.filename and exc.strerror:
        text = f"{exc.filename}: {exc.strerror}"
    return " ".join(text.split())
