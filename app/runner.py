"""Job runners: where the work of a job executes.

All three give ``submit(fn, *args) -> future`` with ``result()``, ``cancel()``, ``done()`` and
``add_done_callback()`` (concurrent.futures' interface, which Dask's futures share):

- :class:`InlineRunner`: threads in this process (tests, debugging);
- :class:`ProcessRunner`: a pool of *spawned* processes with BLAS threads capped to one (the
  embedded default: the engine's small matrices gain nothing from threaded BLAS, and spawn avoids
  forking a process that holds database connections and threads);
- :class:`DaskRunner`: a Dask distributed scheduler, so sweeps scale out on an existing cluster.
"""
from __future__ import annotations

import abc
import multiprocessing
import os
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool

BLAS_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _cap_blas() -> None:
    os.environ.update(BLAS_ENV)


class Runner(abc.ABC):
    name = "runner"

    @abc.abstractmethod
    def submit(self, fn, *args, **kwargs):
        """Schedule ``fn(*args, **kwargs)``; returns a future."""

    @abc.abstractmethod
    def shutdown(self) -> None:
        """Stop accepting work and release the workers."""

    @property
    def workers(self) -> int:
        return 1


class _PoolRunner(Runner):
    """A runner over a concurrent.futures executor."""

    def __init__(self, pool, max_workers: int):
        self._pool = pool
        self._n = max_workers

    def submit(self, fn, *args, **kwargs) -> Future:
        return self._pool.submit(fn, *args, **kwargs)

    def shutdown(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)

    @property
    def workers(self) -> int:
        return self._n


class InlineRunner(_PoolRunner):
    name = "inline"

    def __init__(self, max_workers: int = 2):
        super().__init__(ThreadPoolExecutor(max_workers=max_workers, thread_name_prefix="axleload-job"), max_workers)


class ProcessRunner(_PoolRunner):
    name = "process"

    def __init__(self, max_workers: int = 2):
        super().__init__(self._new_pool(max_workers), max_workers)

    @staticmethod
    def _new_pool(max_workers: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=max_workers, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_cap_blas)

    def submit(self, fn, *args, **kwargs) -> Future:
        try:
            return self._pool.submit(fn, *args, **kwargs)
        except BrokenProcessPool:
            # A worker died (killed for memory, say): the pool refuses all work from then on. Start a
            # new one; the jobs the dead pool held have already failed with the error.
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = self._new_pool(self._n)
            return self._pool.submit(fn, *args, **kwargs)


class DaskRunner(Runner):
    name = "dask"

    def __init__(self, address: str):
        from distributed import Client

        self.client = Client(address, set_as_default=False)

    def submit(self, fn, *args, **kwargs):
        # pure=False: two submissions of the same case are two jobs, not one cached result.
        return self.client.submit(fn, *args, pure=False, **kwargs)

    def shutdown(self) -> None:
        self.client.close()

    @property
    def workers(self) -> int:
        return max(1, sum(w.get("nthreads", 1) for w in self.client.scheduler_info()["workers"].values()))


def make_runner(settings) -> Runner:
    if settings.executor == "dask":
        return DaskRunner(settings.dask_address)
    if settings.executor == "inline":
        return InlineRunner(settings.max_workers)
    return ProcessRunner(settings.max_workers)
