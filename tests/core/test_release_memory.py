"""release_free_memory: the heap's free pages back to the system, where glibc has the call."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from eqapp.core import memory


def _rss() -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    raise AssertionError("no VmRSS")


@pytest.mark.skipif(memory._trim() is None, reason="no malloc_trim (not glibc)")
def test_freed_heap_arrays_leave_the_process_s_memory():
    # many arrays below the mmap threshold (raised by a large free first, as a long clip's
    # work does), all touched, then freed: glibc keeps their pages until trimmed
    big = np.ones(64 * 2**20 // 8)
    del big
    parts = [np.ones(2**20 // 8) for _ in range(256)]  # 256 MiB of 1 MiB arrays
    before = _rss()
    del parts
    memory.release_free_memory()
    assert _rss() < before - 128 * 2**20


def test_without_malloc_trim_it_is_a_no_op(monkeypatch):
    monkeypatch.setattr(memory, "_trim", lambda: None)
    assert memory.release_free_memory() is False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's call")
def test_it_can_be_called_when_nothing_is_free():
    memory.release_free_memory()
    memory.release_free_memory()
