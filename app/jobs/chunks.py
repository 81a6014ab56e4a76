"""Work split into chunks on a runner: the accuracy study's trucks and a record's windows.

:class:`ChunkedRun` hands one task per chunk to a runner (:mod:`app.runner`: the process pool or a
Dask cluster, the service's or the CLI's own), collects each chunk's value as it ends (in whatever
order the workers finish them), adds up the chunks' progress reports into one fraction, runs a chunk
whose worker died once more, and stops every task when the work is no longer wanted.
:class:`JobChunks` is the same for a job of the service: progress written to the store (at most every
:data:`PROGRESS_WRITE_S`), the futures tracked so that ``DELETE`` stops them.

A chunk's task is a top-level function taking plain data and a ``progress`` keyword (the fraction
of its chunk done), like every job's work (:mod:`app.tasks`).
"""
from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable, Sequence

from ..runner import JobCancelled, WorkerDied

log = logging.getLogger(__name__)

#: Chunks aimed at per worker, and the most units (trucks, windows) in one chunk.
CHUNKS_PER_WORKER = 4
MAX_CHUNK = 64
#: Shortest interval between two progress writes of a job (s).
PROGRESS_WRITE_S = 0.25


def chunk_ranges(n: int, workers: int, max_chunk: int = MAX_CHUNK) -> list[range]:
    """``range(n)`` cut into consecutive chunks: about :data:`CHUNKS_PER_WORKER` per worker (a worker
    left with the last, slow chunk idles the others less), at most ``max_chunk`` each."""
    size = max(1, min(max_chunk, -(-n // (max(1, workers) * CHUNKS_PER_WORKER))))
    return [range(start, min(n, start + size)) for start in range(0, n, size)]


class ChunkFailed(RuntimeError):
    """A chunk's task failed; ``cause`` is its exception (the text of the work's own error)."""

    def __init__(self, chunk: range, cause: BaseException):
        super().__init__(str(cause))
        self.chunk, self.cause = chunk, cause


class ChunkedRun:
    """One task per chunk on ``runner``: ``task(*args_of(chunk), progress=...)``.

    ``report(fraction)`` (optional) is called with the fraction of all units done, at most every
    ``report_s``; it returns False once the work is no longer wanted, which stops every task.
    """

    def __init__(self, runner, task, args_of: Callable[[range], tuple], report: Callable[[float], bool] | None = None,
                 report_s: float = PROGRESS_WRITE_S, futures: list | None = None):
        self.runner, self.task, self.args_of, self.report, self.report_s = runner, task, args_of, report, report_s
        self.futures = [] if futures is None else futures  # (a list the service tracks: DELETE cancels them)
        self._done: queue.SimpleQueue = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._units: dict[tuple[int, int], float] = {}  # a chunk → its units done (whole once it has ended)
        self._total = 0
        self._attempts: dict[tuple[int, int], int] = {}
        self._written = 0.0
        self.wanted = True
        self.outstanding = 0

    def start(self, chunks: Sequence[range]) -> None:
        self._total += sum(len(c) for c in chunks)
        for chunk in chunks:
            self._submit(chunk)

    def _submit(self, chunk: range) -> None:
        key = (chunk.start, chunk.stop)
        self._attempts[key] = self._attempts.get(key, 0) + 1
        future = self.runner.submit(self.task, *self.args_of(chunk),
                                    on_progress=lambda fraction, chunk=chunk: self._progress(chunk, fraction))
        self.futures.append(future)
        self.outstanding += 1
        future.add_done_callback(lambda f, chunk=chunk: self._done.put((chunk, f)))

    def _progress(self, chunk: range, fraction: float) -> bool:
        key = (chunk.start, chunk.stop)
        with self._lock:
            if self._units.get(key, 0.0) < len(chunk):
                self._units[key] = max(self._units.get(key, 0.0), float(fraction) * len(chunk))
        return self._report()

    def _report(self, force: bool = False) -> bool:
        if self.report is None:
            return self.wanted
        with self._lock:
            now = time.monotonic()
            if not force and now - self._written < self.report_s:
                return self.wanted
            self._written = now
            done = sum(self._units.values())
        if self.report(done / max(1, self._total)) is False:
            self.wanted = False
        return self.wanted

    @property
    def fraction(self) -> float:
        with self._lock:
            return sum(self._units.values()) / max(1, self._total)

    def next(self, timeout: float | None = None) -> tuple[range, object] | None:
        """The next chunk to end and its value (None after ``timeout`` s with none ended).

        Raises :class:`~app.runner.JobCancelled` once the work is no longer wanted (a task cancelled,
        a report refused) and :class:`ChunkFailed` for a chunk whose task failed (a chunk whose worker
        died is run once more first).
        """
        while True:
            try:
                chunk, future = self._done.get(timeout=timeout)
            except queue.Empty:
                return None
            self.outstanding -= 1
            value, exc = _outcome(future)
            if isinstance(exc, JobCancelled) or not self.wanted:
                raise JobCancelled()
            if isinstance(exc, WorkerDied) and self._attempts[(chunk.start, chunk.stop)] < 2:
                log.warning("a worker died in chunk %d-%d; running it again", chunk.start, chunk.stop - 1)
                with self._lock:
                    self._units.pop((chunk.start, chunk.stop), None)
                self._submit(chunk)
                continue
            if exc is not None:
                raise ChunkFailed(chunk, exc)
            with self._lock:
                self._units[(chunk.start, chunk.stop)] = float(len(chunk))
            if not self._report(force=self.outstanding == 0):
                raise JobCancelled()
            return chunk, value

    def stop(self) -> None:
        """Stop every task still queued or running."""
        for future in list(self.futures):
            if not future.done():
                self.runner.cancel(future)


def _outcome(future) -> tuple[object, BaseException | None]:
    from ..service import JobService

    return JobService.outcome(future)


class JobChunks(ChunkedRun):
    """A :class:`ChunkedRun` as the work of the service's job ``job_id``: its progress goes to the store
    (``message`` says what is done: ``message(fraction)``), its futures are tracked for ``DELETE``."""

    def __init__(self, service, job_id: str, task, args_of, message: Callable[[float], str],
                 span: tuple[float, float] = (0.0, 0.95)):
        self.service, self.job_id = service, job_id
        lo, width = span[0], span[1] - span[0]

        def report(fraction: float) -> bool:
            return service.store.set_progress(job_id, 100.0 * (lo + width * fraction), message(fraction))

        super().__init__(service.runner, task, args_of, report)
        service.track(job_id, self.futures)

    def one(self, fn, *args):
        """Run one task of the job (not a chunk: its preparation, say) and return its value; raises its
        error, or :class:`~app.runner.JobCancelled` if the job is dismissed meanwhile."""
        future = self.service.runner.submit(fn, *args)
        self.futures.append(future)
        value, exc = self.service.outcome(future)  # (waits for it)
        if isinstance(exc, JobCancelled) or self.service.store.status(self.job_id) != "running":
            raise JobCancelled()
        if exc is not None:
            raise exc
        return value
