"""The newest-wins runner: sync for tests, one worker otherwise, superseded jobs dropped."""

from __future__ import annotations

import threading

import pytest

from eqapp.core.document.pipeline import LatestWinsRunner


def test_sync_mode_delivers_before_submit_returns():
    got = []
    runner = LatestWinsRunner(got.append, sync=True)
    job = runner.submit("apply", lambda: 42, note="x")
    assert [o.value for o in got] == [42] and got[0].job is job
    assert job.serial == 1 and job.meta == {"note": "x"}
    assert runner.is_latest(job) and not runner.busy


def test_errors_come_back_as_outcomes_with_the_traceback():
    got = []
    runner = LatestWinsRunner(got.append, sync=True)
    runner.submit("apply", lambda: 1 / 0)
    assert isinstance(got[0].error, ZeroDivisionError) and got[0].value is None
    assert "ZeroDivisionError" in got[0].details


def test_only_the_newest_pending_job_of_a_kind_runs():
    release = threading.Event()
    ran, got = [], []
    runner = LatestWinsRunner(got.append)

    def job(k):
        def run():
            if k == 0:
                release.wait(5)
            ran.append(k)
            return k

        return run

    jobs = [runner.submit("apply", job(k)) for k in range(5)]
    other = runner.submit("decompose", lambda: "d")
    assert runner.busy and not runner.is_latest(jobs[0]) and runner.is_latest(jobs[-1])
    release.set()
    runner.wait()
    assert ran == [0, 4]  # 1..3 were superseded before they started
    assert sorted(str(o.value) for o in got) == ["0", "4", "d"]
    assert runner.latest_serials() == {"apply": 5, "decompose": other.serial}
    assert not runner.busy
    runner.shutdown()


def test_force_sync_and_shutdown_are_safe_to_repeat():
    got = []
    runner = LatestWinsRunner(got.append)
    runner.submit("a", lambda: 1)
    runner.wait()
    runner.shutdown()
    runner.shutdown()
    runner.force_sync()
    runner.submit("a", lambda: 2)
    assert [o.value for o in got] == [1, 2]


def test_wait_times_out_on_a_stuck_job():
    block = threading.Event()
    runner = LatestWinsRunner(lambda o: None)
    runner.submit("a", lambda: block.wait(5))
    with pytest.raises(TimeoutError):
        runner.wait(timeout=0.05)
    block.set()
    runner.shutdown()
