"""Setting aside another context that is current on this thread (a Qt window's) while the
headless EGL context is used, and putting it back afterwards.

With libglvnd a thread has one current GL context across GLX and EGL. While a window's GLX
context is current, ``eglMakeCurrent`` for the headless context quietly leaves the window's
in place, and the headless drawing lands in the window's context (garbage, GL errors). The
other way round, a headless context left current stops Qt from making its own current ("Failed
to make context current", then a crash in the first paint). So the window's context, GLX or
EGL, is released first and restored after.
"""

from __future__ import annotations

import ctypes
import sys
from typing import NamedTuple


class _Saved(NamedTuple):
    api: str  # "glx" or "egl"
    args: tuple  # what makes it current again


def _load(name: str):
    if not sys.platform.startswith("linux"):
        return None
    try:
        return ctypes.CDLL(name)
    except OSError:
        return None


_GLX = _load("libGL.so.1")
_EGL = _load("libEGL.so.1")
if _GLX is not None:
    for _fn in ("glXGetCurrentContext", "glXGetCurrentDisplay"):
        getattr(_GLX, _fn).restype = ctypes.c_void_p
    _GLX.glXGetCurrentDrawable.restype = ctypes.c_ulong
    _GLX.glXMakeCurrent.argtypes = (ctypes.c_void_p, ctypes.c_ulong, ctypes.c_void_p)
if _EGL is not None:
    for _fn in ("eglGetCurrentContext", "eglGetCurrentDisplay", "eglGetCurrentSurface"):
        getattr(_EGL, _fn).restype = ctypes.c_void_p
    _EGL.eglMakeCurrent.argtypes = (ctypes.c_void_p,) * 4
_EGL_DRAW, _EGL_READ = 0x3059, 0x305A


def release_current() -> _Saved | None:
    """Make no context current on this thread; returns what was current, for restore."""
    if _GLX is not None and _GLX.glXGetCurrentContext():
        saved = _Saved(
            "glx",
            (
                _GLX.glXGetCurrentDisplay(),
                _GLX.glXGetCurrentDrawable(),
                _GLX.glXGetCurrentContext(),
            ),
        )
        _GLX.glXMakeCurrent(saved.args[0], 0, None)
        return saved
    if _EGL is not None and _EGL.eglGetCurrentContext():
        display = _EGL.eglGetCurrentDisplay()
        saved = _Saved(
            "egl",
            (
                display,
                _EGL.eglGetCurrentSurface(_EGL_DRAW),
                _EGL.eglGetCurrentSurface(_EGL_READ),
                _EGL.eglGetCurrentContext(),
            ),
        )
        _EGL.eglMakeCurrent(display, None, None, None)
        return saved
    return None


def restore_current(saved: _Saved | None) -> None:
    if saved is None:
        return
    if saved.api == "glx":
        _GLX.glXMakeCurrent(*saved.args)
    else:
        _EGL.eglMakeCurrent(*saved.args)
