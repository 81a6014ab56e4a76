"""Job runners: where the work of a job executes.

All three give ``submit(fn, *args, on_progress=None, **kwargs) -> future`` (a future with
``result()``, ``exception()``, ``cancelled()``, ``done()`` and ``add_done_callback()``, the
interface concurrent.futures and Dask share) and ``cancel(future)``, which stops the work whether
it is queued or running:

- :class:`InlineRunner`: threads in this process (tests, debugging); a running job stops at its
  next progress report;
- :class:`ProcessRunner`: a pool of *spawned* worker processes managed here (the embedded default).
  Each worker runs one task at a time; a task that is cancelled while it runs has its worker
  killed (and replaced), a worker that dies fails only the task it held, and workers end when the
  service does, even when the service is killed;
- :class:`DaskRunner`: a Dask distributed scheduler, so sweeps scale out on an existing cluster.
  Its workers need neither the job store nor the service's disk: progress comes back as Dask
  events, cancellation goes out as a Dask ``Event``, and results come back through Dask.

``on_progress(fraction)`` is called in the service process with the fraction done (0..1); the task
is given a ``progress`` keyword argument to report with (see :mod:`app.tasks`). It returns False
when the job is no longer wanted.
"""
from __future__ import annotations

import abc
import inspect
import logging
import multiprocessing
import os
import pickle
import threading
import time
import uuid
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor, wait

log = logging.getLogger(__name__)

BLAS_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
#: How often a busy pool slot checks its worker and the task's cancellation (s).
POLL_S = 0.05
#: How often a worker checks that the service that started it is still there (s).
PARENT_CHECK_S = 0.5
#: How long a shutdown waits for running threads and Dask tasks to stop at their next progress report (s).
STOP_WAIT_S = 10.0


def _cap_blas() -> None:
    os.environ.update(BLAS_ENV)


class JobCancelled(Exception):
    """The job was cancelled (dismissed) while it was queued or running."""


class WorkerDied(RuntimeError):
    """The worker process running a task ended without answering (killed, out of memory, crashed)."""


class Runner(abc.ABC):
    name = "runner"
    #: Whether workers see the service's disk (they then write results there themselves).
    shares_disk = True

    @abc.abstractmethod
    def submit(self, fn, *args, on_progress=None, **kwargs):
        """Schedule ``fn(*args, **kwargs)``; returns a future."""

    def cancel(self, future) -> None:
        """Stop a task: drop it if queued, stop it if running (its future then fails with JobCancelled)."""
        future.cancel()

    @abc.abstractmethod
    def shutdown(self) -> None:
        """Stop accepting work and release the workers."""

    def prestart(self, warm=None) -> None:
        """Get the workers ready before a burst of tasks (only a pool of processes has anything to do)."""

    @property
    def workers(self) -> int:
        return 1


def process_alive(pid: int) -> bool:
    """Whether a process exists and is not a zombie (Linux /proc; for monitoring and tests)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(") ", 1)[1][0] != "Z"
    except FileNotFoundError:
        return False


def _picklable(exc: BaseException) -> BaseException:
    """``exc`` itself if it survives pickling, else a RuntimeError with its text."""
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:  # noqa: BLE001
        return RuntimeError(f"{type(exc).__name__}: {exc}")


def _takes_progress(fn) -> bool:
    """Whether ``fn`` has a ``progress`` parameter (a thread then gets one, so that a shutdown can stop it)."""
    try:
        return "progress" in inspect.signature(fn).parameters
    except (TypeError, ValueError):  # a builtin without a signature
        return False


# ----------------------------------------------------------------------------------------------
# Threads
class InlineRunner(Runner):
    """Threads of this process: a running task stops at its next progress report once cancelled or shut down
    (:class:`JobCancelled`); :meth:`shutdown` waits for that, at most ``stop_wait_s``."""

    name = "inline"

    def __init__(self, max_workers: int = 2, stop_wait_s: float = STOP_WAIT_S):
        self._pool = ThreadPoolExecutor(max_workers=max_workers, thread_name_prefix="axleload-job")
        self._n = max_workers
        self._stop_wait_s = stop_wait_s
        self._closed = threading.Event()
        self._lock = threading.Lock()
        self._unfinished: set[Future] = set()

    def submit(self, fn, *args, on_progress=None, **kwargs) -> Future:
        closed = self._closed

        def progress(fraction: float) -> None:
            if closed.is_set() or on_progress is not None and on_progress(fraction) is False:
                raise JobCancelled()

        if on_progress is not None or _takes_progress(fn):
            kwargs["progress"] = progress
        with self._lock:
            if closed.is_set():
                raise RuntimeError("the runner is shut down")
            future = self._pool.submit(fn, *args, **kwargs)
            self._unfinished.add(future)
        future.add_done_callback(self._unfinished.discard)
        return future

    def shutdown(self) -> None:
        with self._lock:
            self._closed.set()
            unfinished = list(self._unfinished)
        self._pool.shutdown(wait=False, cancel_futures=True)
        _done, running = wait([f for f in unfinished if not f.cancelled()], timeout=self._stop_wait_s)
        if running:
            log.warning("shutdown: %d task(s) still running after %.0f s", len(running), self._stop_wait_s)

    @property
    def workers(self) -> int:
        return self._n


# ----------------------------------------------------------------------------------------------
# Processes
class _PipeProgress:
    """A task's ``progress`` in a pool worker: sends the fraction to the service over the pipe."""

    def __init__(self, conn):
        self._conn = conn

    def __call__(self, fraction: float) -> None:
        self._conn.send(("progress", float(fraction)))


def _watch_parent(parent_pid: int) -> None:
    # A worker must not outlive its service (killed with SIGKILL, say): nothing else would stop it.
    while os.getppid() == parent_pid:
        time.sleep(PARENT_CHECK_S)
    os._exit(70)


def _die_with_parent(parent_pid: int) -> None:
    """Linux: have the kernel kill this process when the thread that started it ends (the service
    killed, say); elsewhere a thread polls for a new parent (below)."""
    try:
        import ctypes
        import signal

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent_pid:  # it died before the request was made
        os._exit(70)


def _worker_main(conn, parent_pid: int, warm=None) -> None:
    """A pool worker's life: run ``warm()`` (if given), then tasks from the pipe one at a time until
    the pipe closes."""
    _die_with_parent(parent_pid)
    _cap_blas()
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True, name="parent-watch").start()
    if warm is not None:
        try:
            warm()
        except Exception:  # noqa: BLE001 - a failed warm-up only loses time: the task imports what it needs
            log.exception("worker warm-up failed")
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        if message is None:
            return
        fn, args, kwargs, wants_progress = message
        conn.send(("started", os.getpid()))
        if wants_progress:
            kwargs["progress"] = _PipeProgress(conn)
        try:
            reply = ("ok", fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - every failure goes back to the service
            reply = ("error", _picklable(exc))
        try:
            conn.send(reply)
        except Exception as exc:  # noqa: BLE001 - an unpicklable result
            conn.send(("error", RuntimeError(f"the task's result could not be returned: {exc}")))


class _Task:
    __slots__ = ("fn", "args", "kwargs", "future", "on_progress", "cancel", "pid")

    def __init__(self, fn, args, kwargs, on_progress):
        self.fn, self.args, self.kwargs, self.on_progress = fn, args, kwargs, on_progress
        self.pid: int | None = None  # of the worker running it
        self.future: Future = Future()
        self.cancel = threading.Event()


class _Worker:
    def __init__(self, ctx, warm=None):
        self.conn, child = ctx.Pipe(duplex=True)
        self.process = ctx.Process(target=_worker_main, args=(child, os.getpid(), warm), daemon=True,
                                   name="axleload-worker")
        self.process.start()
        child.close()

    def stop(self) -> None:
        """Kill the process now (SIGKILL) and reap it."""
        if self.process.is_alive():
            self.process.kill()
        self.process.join(timeout=5)
        self.conn.close()


class ProcessRunner(Runner):
    """A pool of spawned worker processes; one slot thread per worker feeds it tasks.

    Unlike :class:`concurrent.futures.ProcessPoolExecutor`, a failure stays with its task: a
    worker that dies fails the one task it was running (:class:`WorkerDied`) and is replaced,
    cancelling a running task kills its worker, and cancelled futures never disturb the pool.
    """

    name = "process"

    def __init__(self, max_workers: int = 2):
        self._n = max_workers
        self._ctx = multiprocessing.get_context("spawn")
        self._queue: deque[_Task] = deque()
        self._cond = threading.Condition()
        self._closed = False
        self._workers: dict[int, _Worker] = {}
        self._tasks: dict[int, _Task] = {}  # id(future) → task, while it is unfinished
        self._to_start: set[int] = set()  # slots asked to start their worker before any task (prestart)
        self._warm = None
        self._slots = [threading.Thread(target=self._slot, args=(i,), daemon=True, name=f"axleload-slot-{i}")
                       for i in range(max_workers)]
        for thread in self._slots:
            thread.start()

    @property
    def workers(self) -> int:
        return self._n

    def worker_pids(self) -> list[int]:
        """Process ids of the live workers (for monitoring and tests)."""
        with self._cond:
            return [w.process.pid for w in self._workers.values() if w.process.is_alive()]

    def worker_pid(self, future) -> int | None:
        """Process id of the worker running a task (None when it is not running)."""
        with self._cond:
            task = self._tasks.get(id(future))
        return None if task is None else task.pid

    def prestart(self, warm=None) -> None:
        """Start the workers now rather than at their first task, each running ``warm()`` (a
        picklable callable: imports, say) while it waits, so a burst of tasks finds them ready.

        The slot threads start them: a worker's life is tied to the thread that started it.
        """
        with self._cond:
            if warm is not None:
                self._warm = warm
            self._to_start.update(range(self._n))
            self._cond.notify_all()

    def submit(self, fn, *args, on_progress=None, **kwargs) -> Future:
        task = _Task(fn, args, kwargs, on_progress)
        with self._cond:
            if self._closed:
                raise RuntimeError("the runner is shut down")
            self._queue.append(task)
            self._tasks[id(task.future)] = task
            self._cond.notify()
        task.future.add_done_callback(self._forget)
        return task.future

    def _forget(self, future) -> None:
        with self._cond:
            self._tasks.pop(id(future), None)

    def cancel(self, future) -> None:
        if future.cancel():
            return
        with self._cond:
            task = self._tasks.get(id(future))
        if task is not None:
            task.cancel.set()

    def shutdown(self) -> None:
        with self._cond:
            self._closed = True
            queued = list(self._queue)
            self._queue.clear()
            self._cond.notify_all()
        for task in queued:
            task.future.cancel()
        for thread in self._slots:
            thread.join(timeout=5)
        with self._cond:
            workers = list(self._workers.values())
            self._workers.clear()
        for worker in workers:
            worker.stop()

    # -- the slot threads -----------------------------------------------------------------------
    def _next(self, slot: int) -> _Task | None:
        while True:
            with self._cond:
                while not self._queue and not self._closed and slot not in self._to_start:
                    self._cond.wait()
                if self._closed:
                    return None
                if slot not in self._to_start:
                    return self._queue.popleft()
                self._to_start.discard(slot)
            self._worker(slot)  # prestart: the worker now, the next task later

    def _worker(self, slot: int) -> _Worker:
        worker = self._workers.get(slot)
        if worker is None or not worker.process.is_alive():
            if worker is not None:
                worker.stop()
            worker = _Worker(self._ctx, self._warm)
            with self._cond:
                self._workers[slot] = worker
        return worker

    def _drop(self, slot: int) -> None:
        with self._cond:
            worker = self._workers.pop(slot, None)
        if worker is not None:
            worker.stop()

    def _slot(self, slot: int) -> None:
        while True:
            task = self._next(slot)
            if task is None:
                break
            if not task.future.set_running_or_notify_cancel():
                continue  # cancelled while queued
            try:
                self._run(slot, task)
            except BaseException as exc:  # noqa: BLE001 - the slot must live on whatever happens
                log.exception("pool slot %d: unexpected error", slot)
                self._drop(slot)
                if not task.future.done():
                    task.future.set_exception(_picklable(exc))
        with self._cond:
            worker = self._workers.pop(slot, None)
        if worker is not None:
            # Idle (its task, if any, has ended): killed rather than asked to exit, which would cost the
            # teardown of an interpreter holding the engine, up to a second of the service's shutdown.
            worker.stop()

    def _run(self, slot: int, task: _Task) -> None:
        future = task.future
        for _attempt in (1, 2):  # a worker found dead before it took the task: once more on a new one
            worker = self._worker(slot)
            try:
                worker.conn.send((task.fn, task.args, task.kwargs, task.on_progress is not None))
            except (pickle.PicklingError, TypeError, AttributeError) as exc:
                future.set_exception(_picklable(exc))  # nothing was written: the worker is fine
                return
            except OSError:
                self._drop(slot)
                continue
            started = self._await_start(slot, worker, task)
            if started is None:
                continue
            if not started:
                return
            break
        else:
            future.set_exception(WorkerDied("no worker process could be started for this job"))
            return
        self._await_reply(slot, worker, task)

    def _await_start(self, slot: int, worker: _Worker, task: _Task) -> bool | None:
        """True once the worker took the task; None if it was dead; False if the task ended here."""
        while True:
            if self._stop_requested(slot, task):
                return False
            try:
                if worker.conn.poll(POLL_S):
                    kind, payload = worker.conn.recv()
                    if kind == "started":
                        task.pid = payload
                        return True
            except (EOFError, OSError):
                self._drop(slot)
                return None
            if not worker.process.is_alive() and not worker.conn.poll(0):
                self._drop(slot)
                return None

    def _stop_requested(self, slot: int, task: _Task) -> bool:
        """Kill the worker and end the task if it was cancelled or the runner is closing."""
        if task.cancel.is_set() or self._closed:
            self._drop(slot)
            task.future.set_exception(JobCancelled() if task.cancel.is_set()
                                      else JobCancelled("the service shut down"))
            return True
        return False

    def _await_reply(self, slot: int, worker: _Worker, task: _Task) -> None:
        future = task.future
        while True:
            if self._stop_requested(slot, task):
                return
            try:
                ready = worker.conn.poll(POLL_S)
                message = worker.conn.recv() if ready else None
            except (EOFError, OSError):
                message = ready = None
            except Exception as exc:  # noqa: BLE001 - a reply that cannot be unpickled
                future.set_exception(RuntimeError(f"the worker's reply could not be read: {exc}"))
                self._drop(slot)
                return
            if message is None:
                if ready is None or not worker.process.is_alive():
                    worker.process.join(timeout=1)
                    code = worker.process.exitcode
                    self._drop(slot)
                    how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit code {code}"
                    future.set_exception(WorkerDied(f"the worker process running this job died ({how}); "
                                                    "other jobs were not affected"))
                    return
                continue
            kind, payload = message
            if kind == "progress":
                try:
                    wanted = task.on_progress(payload) if task.on_progress is not None else True
                except Exception:  # noqa: BLE001 - a progress write that failed is not the task's failure
                    log.exception("progress callback failed")
                    wanted = True
                if wanted is False:
                    task.cancel.set()
                continue
            if kind == "ok":
                future.set_result(payload)
            else:
                future.set_exception(payload)
            return


# ----------------------------------------------------------------------------------------------
# Dask
PROGRESS_TOPIC = "axleload-progress"


class DaskProgress:
    """A task's ``progress`` on a Dask worker: an event to the service, and a check for cancellation.

    The service subscribes to :data:`PROGRESS_TOPIC`; it sets the Dask ``Event`` named by ``key``
    to cancel the task, which then stops at its next report.
    """

    def __init__(self, key: str):
        self.key = key

    def __call__(self, fraction: float) -> None:
        from distributed import Event, get_worker

        if Event(self.key).is_set():
            raise JobCancelled()
        get_worker().log_event(PROGRESS_TOPIC, {"key": self.key, "fraction": float(fraction)})


class DaskRunner(Runner):
    name = "dask"
    shares_disk = False

    def __init__(self, address: str):
        from distributed import Client

        self.client = Client(address, set_as_default=False)
        self._handlers: dict[str, object] = {}
        self._keys: dict[int, str] = {}
        self._futures: dict[str, object] = {}  # key → future, while it is unfinished (a shutdown stops them)
        self._cancelled: set[str] = set()
        self._lock = threading.Lock()
        # Progress handlers write to the store: off the client's event loop.
        self._progress_pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="axleload-dask-progress")
        self.client.subscribe_topic(PROGRESS_TOPIC, self._on_event)

    def _on_event(self, event) -> None:
        _timestamp, msg = event
        with self._lock:
            handler = self._handlers.get(msg.get("key"))
        if handler is not None:
            self._progress_pool.submit(handler, msg["fraction"])

    def submit(self, fn, *args, on_progress=None, **kwargs):
        key = f"axleload-{uuid.uuid4().hex}"
        kwargs["progress"] = DaskProgress(key)
        if on_progress is not None:
            with self._lock:
                self._handlers[key] = on_progress
        # pure=False: two submissions of the same case are two jobs, not one cached result.
        future = self.client.submit(fn, *args, pure=False, key=key, **kwargs)
        with self._lock:
            self._keys[id(future)] = key
            self._futures[key] = future
        future.add_done_callback(self._forget)
        return future

    def _forget(self, future) -> None:
        from distributed import Event

        with self._lock:
            key = self._keys.pop(id(future), None)
            self._handlers.pop(key, None)
            self._futures.pop(key, None)
            was_cancelled = key in self._cancelled
            self._cancelled.discard(key)
        if was_cancelled:
            try:
                Event(key, client=self.client).clear()
            except Exception:  # noqa: BLE001 - the scheduler may be gone
                pass

    def cancel(self, future) -> None:
        from distributed import Event

        with self._lock:
            key = self._keys.get(id(future))
            if key is not None:
                self._cancelled.add(key)
        if key is not None:
            Event(key, client=self.client).set()  # a running task stops at its next progress report
        future.cancel()

    def shutdown(self) -> None:
        """Stop this service's tasks on the cluster (which outlives it) at their next report, then disconnect."""
        from distributed import Event
        from distributed import wait as dask_wait

        with self._lock:
            futures = list(self._futures.values())
        try:
            for future in (f for f in futures if not f.done()):
                Event(future.key, client=self.client).set()
            if futures:
                dask_wait(futures, timeout=STOP_WAIT_S)  # (past it a TimeoutError: closing the client releases them)
            self.client.unsubscribe_topic(PROGRESS_TOPIC)
        except Exception as exc:  # noqa: BLE001 - the scheduler may be gone already, or the tasks still run
            log.warning("shutdown: the Dask tasks could not all be stopped: %r", exc)
        finally:
            self.client.close()
            self._progress_pool.shutdown(wait=False)

    @property
    def workers(self) -> int:
        return max(1, sum(w.get("nthreads", 1) for w in self.client.scheduler_info()["workers"].values()))


def make_runner(settings, max_workers: int | None = None) -> Runner:
    n = max_workers or settings.max_workers
    if settings.executor == "dask":
        return DaskRunner(settings.dask_address)
    if settings.executor == "inline":
        return InlineRunner(n)
    return ProcessRunner(n)
