"""Many clips through one recipe on Dask: a LocalCluster of processes by default, an
existing scheduler on request.

``eqapp.batch(recipe, inputs, out_dir, client=None, **options) -> Report`` (see
:func:`eqapp.batch.runner.run_batch` for the options). The package itself is callable, so
``eqapp.batch(...)`` works whether ``eqapp.batch`` was first reached as the function (through
``eqapp``'s lazy table) or imported as this package.

Modules: ``inputs`` (discovery, output tree, no overwriting), ``manifest`` (hashes and
``--resume``), ``task`` (what runs on a worker), ``report``, ``progress``, ``runner``.
"""

from __future__ import annotations

import sys
import types


def batch(recipe, inputs, out_dir, client=None, **options):
    """Apply ``recipe`` (a path or a dict) to every clip of ``inputs`` (files, folders,
    globs), outputs mirrored under ``out_dir``; returns the Report."""
    from .runner import run_batch

    return run_batch(recipe, inputs, out_dir, client, **options)


def __getattr__(name: str):
    if name in ("Report", "ClipResult"):
        from . import report

        return getattr(report, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class _CallableModule(types.ModuleType):
    def __call__(self, recipe, inputs, out_dir, client=None, **options):
        return batch(recipe, inputs, out_dir, client, **options)


sys.modules[__name__].__class__ = _CallableModule
