"""Which GL libraries to hand moderngl, so it never runs ``ldconfig`` to find them.

glcontext looks the libraries up with ``ctypes.util.find_library``, which forks ``ldconfig``.
A fork while a worker thread is inside numpy can deadlock the child (OpenBLAS's fork
handlers), and the window forks exactly then: it creates its GL context while the first
decomposition runs. Naming the sonames Debian and every glibc system ship avoids the fork.
"""

from __future__ import annotations

import sys

_LINUX_X11 = {"libgl": "libGL.so.1", "libx11": "libX11.so.6"}
_LINUX_EGL = {"libgl": "libGL.so.1", "libegl": "libEGL.so.1"}


def context_libraries(backend: str) -> dict[str, str]:
    """Keyword arguments for moderngl's context functions on this platform."""
    if not sys.platform.startswith("linux"):
        return {}
    return dict(_LINUX_EGL if backend == "egl" else _LINUX_X11)
