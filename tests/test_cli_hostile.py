"""`eqapp info` on hostile files and pipes (issue 13): one line on stderr and status 2, JSON
that is always JSON, and a closed pipe that ends quietly."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from eqapp.cli import main
from eqapp.commands._common import dumps

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "resources" / "clips" / "sample_walk.bvh"


def _eqapp(*args, timeout=60):
    return subprocess.run(
        [sys.executable, "-m", "eqapp", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_json_output_never_holds_infinity_or_nan():
    text = dumps({"fps": math.inf, "values": [math.nan, 1.5, -math.inf], "n": 3})
    assert json.loads(text) == {"fps": None, "values": [None, 1.5, None], "n": 3}
    assert "Infinity" not in text and "NaN" not in text


def test_info_json_of_a_5e_324_frame_time_prints_no_infinity(tiny_text, write_bvh, capsys):
    path = write_bvh(tiny_text.replace("Frame Time: 0.04", "Frame Time: 5e-324"))
    assert main(["info", str(path), "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.startswith(f"eqapp: error: {path}:18: 'Frame Time: 4.94066e-324'")


@pytest.mark.parametrize("name", ["/dev/zero", "/dev/urandom"])
def test_info_on_a_device_is_one_line(name):
    result = _eqapp("info", name, timeout=30)
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.splitlines() == [
        f"eqapp: error: {name}: this is a device or socket, not a regular file; refused"
    ]


def test_info_on_a_fifo_does_not_hang(tmp_path):
    fifo = tmp_path / "clip.bvh"
    os.mkfifo(fifo)
    result = _eqapp("info", fifo, timeout=30)  # hung for ever before
    assert result.returncode == 2
    assert result.stderr.splitlines() == [
        f"eqapp: error: {fifo}: this is a FIFO (named pipe), not a regular file; refused"
    ]


def test_info_into_a_closed_pipe_ends_quietly():
    """`eqapp info clip.bvh | head -1`: the reader is gone before eqapp writes."""
    read, write = os.pipe()
    os.close(read)
    try:
        result = subprocess.run(
            [sys.executable, "-m", "eqapp", "info", str(SAMPLE), "--json"],
            stdout=write,
            stderr=subprocess.PIPE,
            text=True,
            timeout=60,
        )
    finally:
        os.close(write)
    assert result.stderr == ""  # "[Errno 32] Broken pipe" and status 2 before
    assert result.returncode == 141


def test_info_piped_to_head_prints_the_first_line():
    shell = f"{sys.executable} -m eqapp info {SAMPLE} | head -1; echo status=${{PIPESTATUS[0]}}"
    result = subprocess.run(["bash", "-c", shell], capture_output=True, text=True, timeout=60)
    assert result.stdout.startswith("file:")
    assert result.stderr == ""
    assert result.stdout.strip().splitlines()[-1] in ("status=0", "status=141")


def test_a_bug_is_one_line_with_the_traceback_on_request(monkeypatch, capsys):
    from eqapp import cli

    def broken(args):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(cli.info, "run", broken)
    monkeypatch.delenv("EQAPP_DEBUG", raising=False)
    assert cli.main(["info", "x.bvh"]) == cli.EXIT_INTERNAL
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error: ZeroDivisionError" in err
    monkeypatch.setenv("EQAPP_DEBUG", "1")
    with pytest.raises(ZeroDivisionError):
        cli.main(["info", "x.bvh"])
