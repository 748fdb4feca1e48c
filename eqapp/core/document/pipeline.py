"""Recompute off the UI thread: a frozen request in, a result out, the newest request wins.

The window submits a request on every slider move. One worker thread runs them; a request
that is superseded before it starts is dropped, so a fast drag never queues up work. The
result is handed to ``deliver`` from the worker thread; the window's bridge marshals it to
the UI thread (tests use ``force_sync`` and get it at once).
"""

from __future__ import annotations

import threading
import traceback
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Job:
    """A unit of work that has captured all its inputs: ``run()`` touches no shared state."""

    kind: str
    run: Callable[[], Any]
    serial: int = 0
    meta: dict = field(default_factory=dict, compare=False)


@dataclass(frozen=True)
class Outcome:
    job: Job
    value: Any = None
    error: BaseException | None = None
    details: str = ""


class LatestWinsRunner:
    """One worker; per job kind, only the newest pending job runs."""

    def __init__(self, deliver: Callable[[Outcome], None], sync: bool = False):
        self._deliver = deliver
        self._sync = sync
        self._lock = threading.Lock()
        self._pending: dict[str, Job] = {}
        self._serial = 0
        self._latest: dict[str, int] = {}
        self._finished: dict[str, int] = {}
        self._executor: ThreadPoolExecutor | None = None

    def force_sync(self, sync: bool = True) -> None:
        self._sync = sync

    def submit(self, kind: str, run: Callable[[], Any], **meta) -> Job:
        with self._lock:
            self._serial += 1
            job = Job(kind, run, self._serial, meta)
            self._latest[kind] = job.serial
            self._pending[kind] = job
        if self._sync:
            self._drain(kind)
        else:
            if self._executor is None:
                self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="eqapp")
            self._executor.submit(self._drain, kind)
        return job

    def is_latest(self, job: Job) -> bool:
        """False once a newer job of the same kind was submitted (its result is stale)."""
        with self._lock:
            return self._latest.get(job.kind) == job.serial

    def latest_serials(self) -> dict[str, int]:
        """{kind: serial of the newest job submitted}."""
        with self._lock:
            return dict(self._latest)

    @property
    def busy(self) -> bool:
        """True while the newest job of some kind has not finished."""
        with self._lock:
            return any(self._finished.get(k) != serial for k, serial in self._latest.items())

    def _drain(self, kind: str) -> None:
        with self._lock:
            job = self._pending.pop(kind, None)
        if job is None:  # a newer submission already ran it
            return
        try:
            outcome = Outcome(job, value=job.run())
        except Exception as exc:  # reported to the user by the window, never a crash
            outcome = Outcome(job, error=exc, details=traceback.format_exc())
        with self._lock:
            self._finished[kind] = job.serial
        self._deliver(outcome)

    def wait(self, timeout: float = 10.0) -> None:
        """Block until the queue is empty (tests and shutdown)."""
        if self._executor is None:
            return
        fut: Future = self._executor.submit(lambda: None)
        fut.result(timeout=timeout)

    def shutdown(self) -> None:
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None
