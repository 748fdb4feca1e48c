"""Headless subcommands: each module has ``register(subparsers)``; handlers return exit codes."""

from importlib import import_module

from ..cli import _EXTRA_COMMANDS

_MODULES = ("apply", "metrics", "render")

for _name in _MODULES:
    try:
        _module = import_module(f"{__name__}.{_name}")
    except ModuleNotFoundError as exc:  # a command not built yet
        if exc.name != f"{__name__}.{_name}":
            raise
        continue
    _EXTRA_COMMANDS.append(_module.register)
