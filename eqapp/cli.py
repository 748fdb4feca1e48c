"""The command line, one parser: ``eqapp [FILE] [--no-play]`` opens the window; subcommands
run headless.

Every user error (a bad file, recipe or argument) prints one line to stderr and exits with
status 2; nothing prints a traceback at the user.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence

from .commands import apply, batch, info, metrics, render

EXIT_USAGE = 2
EXIT_INTERNAL = 70  # sysexits' EX_SOFTWARE
#: the subcommand that opens the window; ``eqapp FILE`` means ``eqapp open FILE``
WINDOW = "open"
_HEADLESS = (info, apply, metrics, render, batch)


class UserError(Exception):
    """An error whose message is for the user as it stands."""


def _add_window(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(WINDOW, help="open the window (the default command)")
    p.add_argument(
        "file", nargs="?", metavar="FILE", help="a BVH clip or a recipe (default: the sample walk)"
    )
    p.add_argument("--no-play", action="store_true", help="start paused")
    p.set_defaults(run=_open_window)
    return p


def parser() -> argparse.ArgumentParser:
    """The one parser of every command; ``eqapp --help`` shows the window's options too."""
    top = argparse.ArgumentParser(
        prog="eqapp",
        description="A motion equalizer for animators. With no command, open the window "
        "(on FILE.bvh or RECIPE.json, or the bundled sample walk).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = top.add_subparsers(dest="command", metavar="COMMAND")
    window = _add_window(sub)
    for command in _HEADLESS:
        command.add_parser(sub)
    top.epilog = "the window (eqapp [FILE] [options], or eqapp open ...):\n" + _options_of(window)
    return top


def _options_of(p: argparse.ArgumentParser) -> str:
    text = p.format_help()
    return text[text.index("\n\n") + 2 :].rstrip()


def _open_window(args: argparse.Namespace) -> int:
    from .app import main as app_main

    return app_main(args)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    top = parser()
    commands = set(top._subparsers._group_actions[0].choices)  # type: ignore[union-attr]
    if not argv or (argv[0] not in commands and argv[0] not in ("-h", "--help")):
        argv = [WINDOW, *argv]
    args = top.parse_args(argv)
    return _guarded(lambda: args.run(args))


def _guarded(run: Callable[[], int]) -> int:
    try:
        return _flushed(run)
    except BrokenPipeError:
        return _reader_gone()
    except (UserError, ValueError, OSError) as exc:
        # BVHError and RecipeError are ValueErrors whose messages name file, line and key.
        print(f"eqapp: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # a bug of ours: still one line, the traceback on request
        if os.environ.get("EQAPP_DEBUG"):
            raise
        print(
            f"eqapp: internal error: {type(exc).__name__}: {_one_line(exc)} "
            "(a bug; run with EQAPP_DEBUG=1 for the traceback and please report it)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


def _flushed(run: Callable[[], int]) -> int:
    status = run()
    sys.stdout.flush()  # a closed pipe shows here, inside the guard, not at exit
    return status


def _reader_gone() -> int:
    """``eqapp info ... | head -1``: the reader closed the pipe. Quiet, as `cat` is: stdout
    goes to /dev/null so the interpreter's last flush cannot complain; 141 = 128 + SIGPIPE."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    return 128 + 13


def _one_line(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    if isinstance(exc, OSError) and exc.filename and exc.strerror:
        text = f"{exc.filename}: {exc.strerror}"
    return " ".join(text.split())
