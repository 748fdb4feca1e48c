"""`eqapp batch` on the command line: usage errors, a dry run, and a real `dask scheduler`
with two `dask worker` processes on 127.0.0.1. The commands run in this process through
eqapp.cli.main (the parser and error handling the console script uses), save one run of the
console entry point itself."""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from eqapp.batch.report import REPORT_JSON
from eqapp.cli import main
from eqapp.core.threads import blas_threads
from tests.conftest import TINY

DASK = Path(sys.executable).with_name("dask")


def _run(capsys, *args) -> tuple[int, str, str]:
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def _usage_error(capsys, *args) -> str:
    code, _, err = _run(capsys, *args)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def test_a_bad_recipe_is_one_line_and_exit_2(library, recipe_file, tmp_path):
    recipe = json.loads(recipe_file.read_text())
    recipe["operations"][0]["gains"]["*"]["Q"] = 1.0
    (tmp_path / "bad.json").write_text(json.dumps(recipe))
    args = ["batch", tmp_path / "bad.json", library, "-o", tmp_path / "o"]
    done = subprocess.run(
        [sys.executable, "-m", "eqapp", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.strip() == (
        f"eqapp: error: {tmp_path / 'bad.json'}: operations[0].gains.*.Q: unknown band 'Q'; "
        "bands are A, D3..D1"
    )
    assert not (tmp_path / "o").exists()


def test_a_missing_input_is_one_line_and_exit_2(capsys, recipe_file, tmp_path):
    line = _usage_error(capsys, "batch", recipe_file, tmp_path / "nope", "-o", tmp_path / "o")
    assert f"{tmp_path / 'nope'}: no such file or folder" in line


def test_writing_over_the_inputs_is_refused(capsys, library, recipe_file, tmp_path):
    lib = tmp_path / "lib"
    shutil.copytree(library / "cmu", lib)
    before = {p: p.read_bytes() for p in lib.rglob("*.bvh")}
    line = _usage_error(capsys, "batch", recipe_file, lib, "-o", lib)
    assert "the output would overwrite the input" in line
    assert {p: p.read_bytes() for p in lib.rglob("*.bvh")} == before


def test_workers_must_be_a_positive_number(capsys, library, recipe_file, tmp_path):
    args = ("batch", recipe_file, library, "-o", tmp_path / "o", "--workers", "0")
    code, _, err = _run(capsys, *args)
    assert code == 2 and "--workers: must be a whole number ≥ 1, got '0'" in err


def test_a_dry_run_lists_the_plan_and_writes_nothing(capsys, library, recipe_file, tmp_path):
    code, out, _ = _run(capsys, "batch", recipe_file, library, "-o", tmp_path / "o", "--dry-run")
    assert code == 0
    lines = out.strip().splitlines()
    assert lines[-1] == "5 to run, 0 up to date"
    walk = Path("cmu", "walk.bvh")
    assert f"planned  {library / walk} -> {tmp_path / 'o' / walk}" in lines
    assert not (tmp_path / "o").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def scheduler(tmp_path):
    """The address of a `dask scheduler` with two `dask worker` processes, all stopped after."""
    from distributed import Client

    address = f"tcp://127.0.0.1:{_free_port()}"
    port = address.rsplit(":", 1)[1]
    logs = open(tmp_path / "dask.log", "w")  # noqa: SIM115 - closed in the finally below
    common = {"stdout": logs, "stderr": subprocess.STDOUT, "cwd": tmp_path}
    procs = []
    try:
        procs.append(
            subprocess.Popen(
                [DASK, "scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"],
                **common,
            )
        )
        for name in ("w1", "w2"):
            cmd = [DASK, "worker", address, "--name", name, "--nthreads", "1"]
            cmd += ["--host", "127.0.0.1", "--no-dashboard", "--no-nanny"]
            procs.append(subprocess.Popen(cmd, **common))
        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        logs.close()


def test_a_batch_through_a_running_scheduler(capsys, library, recipe_file, scheduler, tmp_path):
    from distributed import Client

    lib = tmp_path / "lib"
    shutil.copytree(library, lib)
    out = tmp_path / "out"
    args = ("batch", recipe_file, lib, "-o", out, "--scheduler", scheduler)
    code, stdout, stderr = _run(capsys, *args)
    assert code == 0, stderr
    assert "5 ok, 0 failed, 0 skipped" in stdout and "2 workers" in stdout
    # not a terminal: one plain progress line per clip, no bar
    progress = [line for line in stderr.splitlines() if line.startswith("[")]
    assert len(progress) == 5 and progress[-1].startswith("[5/5] ok ")
    assert "clips/s, ETA" in progress[0]
    # workers started by hand (no nanny setting their environment) still run BLAS on 1 thread
    with Client(scheduler) as c:
        # a function of the installed package: the workers cannot import this test module
        threads = c.run(blas_threads)
    assert len(threads) == 2 and set(threads.values()) == {1}
    (lib / "broken.bvh").write_text(TINY[:40])
    code, stdout, _ = _run(capsys, *args, "--resume")
    assert code == 1
    counts = json.loads((out / REPORT_JSON).read_text())["counts"]
    assert counts == {"ok": 0, "failed": 1, "skipped": 5, "cancelled": 0}
    assert f"FAILED {lib / 'broken.bvh'}: broken.bvh" in stdout


def test_an_unreachable_scheduler_is_a_usage_error(
    capsys, monkeypatch, library, recipe_file, tmp_path
):
    import dask

    monkeypatch.setitem(dask.config.config["distributed"]["comm"]["timeouts"], "connect", "1s")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # bound, not listening: nothing answers
        args = ("batch", recipe_file, library, "-o", tmp_path / "o")
        line = _usage_error(capsys, *args, "--scheduler", f"tcp://127.0.0.1:{port}")
    assert f"tcp://127.0.0.1:{port}: cannot reach the Dask scheduler" in line
