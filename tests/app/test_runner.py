"""Runners: errors cross the worker boundary intact, a failure stays with its task, workers die with the service.

All against real spawned processes (and, for the errors, a real Dask cluster).
"""
from __future__ import annotations

import os
import pickle
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from app.errors import InputError
from app.runner import InlineRunner, JobCancelled, ProcessRunner, WorkerDied
from app.runner import process_alive as _alive
from core.errors import CaseError

#: Every exception the engine and the service raise on purpose, with typical arguments.
EXCEPTIONS = [CaseError("vehicles.0.lateral_position", "wheels leave the deck"),
              InputError("grid.vehicles.0.speed", "bad", loc=("grid", "vehicles.0.speed")),
              JobCancelled(), WorkerDied("the worker process running this job died"), ValueError("plain")]


def _same(a: BaseException, b: BaseException) -> bool:
    return type(a) is type(b) and str(a) == str(b) and getattr(a, "field", None) == getattr(b, "field", None) \
        and getattr(a, "loc", None) == getattr(b, "loc", None)


def _raise(exc):
    raise exc


def _die():
    os._exit(3)  # a worker killed from outside (out of memory, a signal) looks like this


def _sleep(seconds: float, progress=None) -> float:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        time.sleep(0.01)
        if progress is not None:
            progress(0.5)
    return seconds


def _pid(progress=None) -> int:
    return os.getpid()


@pytest.mark.parametrize("exc", EXCEPTIONS, ids=lambda e: type(e).__name__)
def test_every_engine_exception_survives_pickling(exc):
    assert _same(pickle.loads(pickle.dumps(exc)), exc)


def test_exceptions_come_back_from_the_process_pool_and_the_pool_lives_on():
    runner = ProcessRunner(max_workers=1)
    try:
        pid = runner.submit(_pid).result(timeout=60)
        for exc in EXCEPTIONS:
            with pytest.raises(type(exc)) as caught:
                runner.submit(_raise, exc).result(timeout=60)
            assert _same(caught.value, exc)
        assert runner.submit(_pid).result(timeout=60) == pid  # the same worker: an error breaks nothing
    finally:
        runner.shutdown()


def test_exceptions_come_back_from_dask(dask_cluster):
    from distributed import Client

    with Client(dask_cluster.scheduler_address, set_as_default=False) as client:
        for exc in EXCEPTIONS:
            with pytest.raises(type(exc)) as caught:
                client.submit(_raise, exc, pure=False).result(timeout=60)
            assert _same(caught.value, exc)


def test_a_dead_worker_fails_only_its_own_task():
    runner = ProcessRunner(max_workers=2)
    try:
        slow = runner.submit(_sleep, 1.5)
        queued = [runner.submit(pow, 2, n) for n in range(4)]
        dying = runner.submit(_die)
        with pytest.raises(WorkerDied, match="exit code 3"):
            dying.result(timeout=60)
        assert slow.result(timeout=60) == 1.5
        assert [f.result(timeout=60) for f in queued] == [1, 2, 4, 8]
        assert runner.submit(pow, 3, 3).result(timeout=60) == 27
    finally:
        runner.shutdown()


def _wait_for_progress(seen: list, timeout_s: float = 30.0) -> None:
    """Until the worker's first progress report has arrived (it has taken its task)."""
    deadline = time.monotonic() + timeout_s
    while not seen:
        assert time.monotonic() < deadline
        time.sleep(0.01)


def test_a_killed_worker_fails_only_its_task_even_with_cancelled_futures_around():
    """The issue's reproduction: queued futures cancelled, then a worker killed by a signal."""
    runner = ProcessRunner(max_workers=1)
    try:
        runner.submit(_pid).result(timeout=60)
        seen = []
        victim = runner.submit(_sleep, 30.0, on_progress=lambda f: seen.append(f) or True)
        cancelled = [runner.submit(_sleep, 30.0) for _ in range(3)]
        for f in cancelled:
            runner.cancel(f)
        # Wait for the worker's first progress report, not just for the future to be marked
        # running: killed before it has taken the task, the worker is replaced and the task rerun.
        _wait_for_progress(seen)
        (pid,) = runner.worker_pids()
        os.kill(pid, signal.SIGKILL)
        with pytest.raises(WorkerDied, match="signal 9"):
            victim.result(timeout=30)
        assert all(f.cancelled() for f in cancelled)
        assert runner.submit(pow, 2, 5).result(timeout=60) == 32  # a new worker took over
        assert pid not in runner.worker_pids()
    finally:
        runner.shutdown()


def test_cancelling_a_running_task_kills_its_worker_within_a_second():
    runner = ProcessRunner(max_workers=1)
    try:
        runner.submit(_pid).result(timeout=60)
        seen = []
        task = runner.submit(_sleep, 60.0, on_progress=seen.append)
        _wait_for_progress(seen)
        (pid,) = runner.worker_pids()
        t0 = time.monotonic()
        runner.cancel(task)
        with pytest.raises(JobCancelled):
            task.result(timeout=5)
        while _alive(pid):
            assert time.monotonic() - t0 < 1.0, "the worker still runs a second after the cancel"
            time.sleep(0.01)
        assert runner.submit(pow, 2, 2).result(timeout=60) == 4
    finally:
        runner.shutdown()


def test_progress_saying_no_stops_the_task():
    for runner in (ProcessRunner(max_workers=1), InlineRunner(max_workers=1)):
        try:
            task = runner.submit(_sleep, 60.0, on_progress=lambda f: False)
            with pytest.raises(JobCancelled):
                task.result(timeout=30)
        finally:
            runner.shutdown()


def test_shutdown_leaves_no_worker():
    runner = ProcessRunner(max_workers=2)
    runner.submit(_sleep, 30.0)
    runner.submit(pow, 2, 2).result(timeout=60)
    pids = runner.worker_pids()
    assert len(pids) == 2
    runner.shutdown()
    assert not any(_alive(p) for p in pids)


def test_workers_end_when_the_service_is_killed(tmp_path):
    """SIGKILL of the service process (no clean-up runs): its workers notice and exit."""
    script = tmp_path / "service.py"
    script.write_text(textwrap.dedent("""
        import time
        from app.runner import ProcessRunner
        import tests.app.test_runner as t

        if __name__ == "__main__":
            runner = ProcessRunner(max_workers=2)
            tasks = [runner.submit(t._sleep, 600.0) for _ in range(2)]
            deadline = time.monotonic() + 120
            while not all(runner.worker_pid(f) for f in tasks) and time.monotonic() < deadline:
                time.sleep(0.05)  # until both workers have started their task
            print(" ".join(str(runner.worker_pid(f)) for f in tasks), flush=True)
            time.sleep(600)
    """))
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True, cwd=root,
                            env={**os.environ, "PYTHONPATH": root})
    try:
        pids = [int(p) for p in proc.stdout.readline().split()]
        assert len(pids) == 2 and all(_alive(p) for p in pids)
        proc.kill()
        proc.wait(timeout=10)
        deadline = time.monotonic() + 2
        while any(_alive(p) for p in pids):
            assert time.monotonic() < deadline, "workers outlived their service"
            time.sleep(0.05)
    finally:
        proc.kill()
        proc.stdout.close()


def _engine_loaded(progress=None) -> bool:
    return "core.cases.case" in sys.modules and "app.schemas" in sys.modules


def test_prestart_starts_every_worker_warm_before_any_task():
    """A sweep's burst of cases finds its workers running, the engine imported (while the service
    expanded the grid); the same workers then take the tasks."""
    from app.tasks import preload

    cold = ProcessRunner(max_workers=1)
    warm = ProcessRunner(max_workers=2)
    try:
        assert cold.submit(_engine_loaded).result(timeout=60) is False  # (the check can fail)
        assert not warm.worker_pids()
        warm.prestart(preload)
        deadline = time.monotonic() + 30
        while len(warm.worker_pids()) < 2:
            assert time.monotonic() < deadline, "prestart did not start both workers"
            time.sleep(0.01)
        started = sorted(warm.worker_pids())
        futures = [warm.submit(_engine_loaded) for _ in range(2)] + [warm.submit(_pid) for _ in range(4)]
        assert [f.result(timeout=60) for f in futures[:2]] == [True, True]
        assert {f.result(timeout=60) for f in futures[2:]} <= set(started)
        assert sorted(warm.worker_pids()) == started
    finally:
        cold.shutdown()
        warm.shutdown()
