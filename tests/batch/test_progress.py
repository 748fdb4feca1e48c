"""Progress: a bar with count, rate and ETA on a terminal, plain lines otherwise."""

from __future__ import annotations

import io

from eqapp.batch.progress import Progress
from eqapp.batch.report import ClipResult


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _feed(stream) -> str:
    p = Progress(3, stream=stream)
    p.update(ClipResult("a.bvh", "out/a.bvh", "ok"))
    p.update(ClipResult("b.bvh", "out/b.bvh", "failed", "b.bvh:3: bad"))
    p.update(ClipResult("c.bvh", "out/c.bvh", "skipped"))
    p.close()
    return stream.getvalue()


def test_plain_lines_when_not_a_terminal():
    lines = _feed(io.StringIO()).splitlines()
    assert len(lines) == 3
    assert lines[0].startswith("[1/3] ok a.bvh (") and "clips/s, ETA" in lines[0]
    assert lines[1].startswith("[2/3] failed b.bvh: b.bvh:3: bad (")
    assert lines[2].startswith("[3/3] skipped c.bvh (") and lines[2].endswith("ETA 0 s)")
    assert "\r" not in "".join(lines)


def test_a_bar_on_a_terminal():
    text = _feed(_Terminal())
    last = text.split("\r")[-1]
    # count, elapsed<ETA, rate, and the last clip
    assert last.startswith("100%") and "| 3/3 [00:00<00:00, " in last
    assert "clip/s, skipped c.bvh]" in last
    assert "[1/3]" not in text  # no plain lines
