"""Runners: a process pool whose worker died is rebuilt, instead of refusing all later work."""
import os

import pytest

from app.runner import ProcessRunner


def _die():
    os._exit(3)  # a worker killed from outside (out of memory, a signal) looks like this


def test_broken_process_pool_is_rebuilt():
    runner = ProcessRunner(max_workers=1)
    try:
        assert runner.submit(pow, 2, 10).result(timeout=60) == 1024
        with pytest.raises(Exception):
            runner.submit(_die).result(timeout=60)
        assert runner.submit(pow, 3, 3).result(timeout=60) == 27  # a new pool took over
    finally:
        runner.shutdown()
