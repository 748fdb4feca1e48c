"""Giving the heap's free pages back to the system once a burst of work is over.

glibc's malloc serves arrays below its mmap threshold from the heap, and that threshold
rises to 32 MiB after the first large array is freed; a long clip's per-joint arrays
(a few MB each) then come from the heap, and the pages a slider move's transient peak
touched stay with the process after they are freed (the window's RSS climbed by a third
of the live arrays from move to move on a 100,000-frame clip). ``malloc_trim(0)`` returns
them; it is cheap (well under a millisecond on a small heap, a few ms on a large one) but
not free, so it is called when the work is done (the session idle after a result), not on
every allocation. A no-op where the C library is not glibc.
"""

from __future__ import annotations

import ctypes
import functools
import sys


@functools.cache
def _trim():
    if not sys.platform.startswith("linux"):
        return None
    try:
        # The soname, not ctypes.util.find_library: that forks ldconfig, and a fork while
        # the worker is inside numpy can deadlock the child (see render/libraries.py).
        libc = ctypes.CDLL("libc.so.6")
        trim = libc.malloc_trim  # glibc only: musl and others have none
    except (OSError, AttributeError):
        return None
    trim.argtypes, trim.restype = [ctypes.c_size_t], ctypes.c_int
    return trim


def release_free_memory() -> bool:
    """Return the heap's free pages to the system (glibc's ``malloc_trim(0)``); True if any
    were, False if none were or the C library has no such call."""
    trim = _trim()
    return bool(trim(0)) if trim is not None else False


__all__ = ["release_free_memory"]
