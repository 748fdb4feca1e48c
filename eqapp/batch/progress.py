"""Batch progress: a tqdm bar (count, rate, ETA) on a terminal, one plain line per clip
otherwise (logs and pipes get no control characters)."""

from __future__ import annotations

import sys
import time

from .report import ClipResult


class Progress:
    """``update(result)`` once per finished clip, ``close()`` at the end."""

    def __init__(self, total: int, stream=None, bar: bool | None = None):
        self.total = total
        self.done = 0
        self.stream = stream if stream is not None else sys.stderr
        self.start = time.perf_counter()
        use_bar = self.stream.isatty() if bar is None else bar
        self._bar = None
        if use_bar:
            from tqdm import tqdm

            self._bar = tqdm(total=total, unit="clip", file=self.stream, dynamic_ncols=True)

    def update(self, result: ClipResult) -> None:
        self.done += 1
        if self._bar is not None:
            self._bar.set_postfix_str(f"{result.status} {result.input}"[-40:], refresh=False)
            self._bar.update(1)
            return
        print(self._line(result), file=self.stream, flush=True)

    def _line(self, result: ClipResult) -> str:
        elapsed = time.perf_counter() - self.start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else 0.0
        text = f"[{self.done}/{self.total}] {result.status} {result.input}"
        if result.error:
            text += f": {result.error}"
        return f"{text} ({rate:.2f} clips/s, ETA {eta:.0f} s)"

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
