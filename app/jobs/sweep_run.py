"""How a sweep's cases run: in chunks handed to the workers, their rows kept in the sweep's table.

The machinery of :mod:`app.jobs.sweep`: :func:`sweep_chunks` splits the cases into tasks,
:class:`SweepRun` hands them to the runner and collects each chunk's outcomes as it ends (in any
order), :class:`SweepProgress` reports cases done, :class:`SweepTable` keeps ``result.json`` (one
row per case) up to date. :func:`run_sweep_cases_task` is the work a task does on a worker.
"""
from __future__ import annotations

import json
import logging
import math
import queue
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING

from core import write_json_atomic

from .. import tasks
from ..runner import JobCancelled, WorkerDied, _picklable
from .simulation import run_case_task, simulated

if TYPE_CHECKING:
    from ..service import JobService
    from ..store import JobStore

log = logging.getLogger(__name__)

SWEEP_SCHEMA = "axleload.sweep/1"
#: Most cases of a sweep handed to a worker as one task, and the tasks aimed at per worker.
MAX_CHUNK = 64
CHUNKS_PER_WORKER = 4
#: Shortest interval between two progress writes of a sweep (s).
PROGRESS_WRITE_S = 0.25
#: Shortest interval between two writes of a running sweep's table (s): a finished chunk of cases
#: shows in ``result.json`` within this time (the dashboard polls a table every 1.5 s).
TABLE_WRITE_S = 1.0


class SweepTable:
    """A sweep's table of rows (``result.json``, schema :data:`SWEEP_SCHEMA`), kept up to date as its
    chunks of cases finish.

    Every row starts ``pending``; a finished case's row becomes ``successful`` (its summary) or
    ``failed`` (its error). The file is rewritten atomically (a reader sees the previous table or the
    next one, never half of one), at most every :data:`TABLE_WRITE_S` while the sweep runs (a write
    serialises every row: one per finished chunk would cost a sweep of many small chunks dearly).
    ``complete`` says whether every case has its final row; a sweep that stops early (dismissed,
    failed, interrupted) marks the rows it did not finish ``not_run``, with the reason.
    """

    def __init__(self, path: Path, parameters: list[str], cases: list[dict]):
        self.path, self.parameters = path, parameters
        self.rows = [{"index": i, "values": c["values"], "status": "pending"} for i, c in enumerate(cases)]
        self.n_done = 0
        self._dirty = True
        self._written = -math.inf

    def put(self, index: int, row: dict) -> None:
        if self.rows[index]["status"] == "pending":
            self.n_done += 1
        self.rows[index] = row
        self._dirty = True

    def wait_s(self) -> float | None:
        """Seconds until unwritten rows are due on disk (0: now); None when the file is current."""
        if not self._dirty:
            return None
        return max(0.0, self._written + TABLE_WRITE_S - time.monotonic())

    def write(self) -> None:
        complete = self.n_done == len(self.rows)
        write_json_atomic({"schema": SWEEP_SCHEMA, "parameters": self.parameters, "n_cases": len(self.rows),
                           "complete": complete, "n_done": self.n_done, "rows": self.rows}, self.path)
        self._dirty = False
        self._written = time.monotonic()

    def close(self, reason: str) -> None:
        """The sweep stops here: the rows it did not finish become ``not_run`` (``reason`` says why), and
        what their cases wrote before it stopped is removed."""
        self.rows = [_not_run(r, reason) for r in self.rows]
        self.write()
        drop_unrun_results(self.path.parent, self.rows)


def drop_unrun_results(directory: Path, rows: list[dict]) -> int:
    """Remove the files of cases whose rows say ``not_run`` (a case a worker finished writing just as
    its sweep stopped: its row cannot say so); returns how many files."""
    cases = Path(directory) / "cases"
    if not cases.is_dir():
        return 0
    unrun = {f"{r['index']:05d}" for r in rows if r.get("status") == "not_run"}
    removed = 0
    for path in cases.iterdir():
        if path.name.split(".", 1)[0] in unrun:
            path.unlink(missing_ok=True)
            removed += 1
    return removed


def _not_run(row: dict, reason: str) -> dict:
    if row.get("status") != "pending":
        return row
    return {"index": row["index"], "values": row.get("values"), "status": "not_run", "reason": reason}


def close_sweep_table(path: Path, reason: str) -> bool:
    """Mark the pending rows of a sweep's table written by a service that is gone ``not_run``."""
    try:
        table = json.loads(path.read_text())
        if table.get("schema") != SWEEP_SCHEMA or table.get("complete", True):
            return False
        table["rows"] = [_not_run(r, reason) for r in table["rows"]]
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return False
    write_json_atomic(table, path)
    try:
        drop_unrun_results(path.parent, table["rows"])
    except (OSError, KeyError, TypeError, ValueError):  # a row without a usable index: nothing to match
        pass
    return True


def sweep_chunks(n_cases: int, workers: int) -> list[range]:
    """The cases of a sweep split into the tasks handed to workers.

    One task per case would cost a hand-over (pickling, a pipe round trip, a store write) per case,
    as much as the case itself for small cases; one task per worker would leave a worker idle at
    the end when the cases differ in cost. About :data:`CHUNKS_PER_WORKER` tasks per worker, at most
    :data:`MAX_CHUNK` cases each, balance the two.
    """
    size = max(1, min(MAX_CHUNK, n_cases // (max(1, workers) * CHUNKS_PER_WORKER)))
    return [range(start, min(n_cases, start + size)) for start in range(0, n_cases, size)]


def same_numbers(a, b, rel: float = 1e-9) -> bool:
    """Whether two JSON values are equal, numbers to a relative ``rel`` (a rerun on another machine
    may differ in the last bits)."""
    if isinstance(a, bool) or isinstance(b, bool) or not isinstance(a, (int, float)) or not isinstance(b, (int, float)):
        if isinstance(a, dict) and isinstance(b, dict):
            return a.keys() == b.keys() and all(same_numbers(a[k], b[k], rel) for k in a)
        if isinstance(a, list) and isinstance(b, list):
            return len(a) == len(b) and all(same_numbers(x, y, rel) for x, y in zip(a, b))
        return a == b
    return math.isclose(a, b, rel_tol=rel, abs_tol=1e-300)


class SweepProgress:
    """A sweep's progress from its tasks' reports: cases done over all cases, written to the store at
    most every :data:`PROGRESS_WRITE_S` (a write per case would be one SQL transaction per case)."""

    def __init__(self, store: JobStore, job_id: str, n_cases: int):
        self.store, self.job_id, self.n = store, job_id, n_cases
        self._running: dict[tuple[int, int], float] = {}  # a running task's chunk → cases of it done
        self._ended: set[tuple[int, int]] = set()  # chunks finished, or given up (rerun case by case)
        self._finished = 0  # cases in finished chunks
        self._lock = threading.Lock()
        self._last_write = 0.0
        self._wanted = True

    def report(self, chunk: range, fraction: float) -> bool:
        """A task's report (``fraction`` of ``chunk`` done); False once the sweep is no longer wanted."""
        key = (chunk.start, chunk.stop)
        with self._lock:
            if key not in self._ended:  # (a late report of a chunk already counted)
                self._running[key] = max(self._running.get(key, 0.0), fraction * len(chunk))
            if time.monotonic() - self._last_write < PROGRESS_WRITE_S:
                return self._wanted
            return self._write()

    def finished(self, chunk: range) -> bool:
        """A task's cases are in the table; False once the sweep is no longer wanted."""
        with self._lock:
            self._forget((chunk.start, chunk.stop))
            self._finished += len(chunk)
            return self._write()

    def forget(self, chunk: range) -> None:
        """A chunk whose worker died: its cases count again as each is rerun alone."""
        with self._lock:
            self._forget((chunk.start, chunk.stop))

    def _forget(self, key: tuple[int, int]) -> None:
        self._running.pop(key, None)
        self._ended.add(key)

    def _write(self) -> bool:
        done = self._finished + sum(self._running.values())
        self._last_write = time.monotonic()
        self._wanted = self.store.set_progress(self.job_id, 100.0 * done / self.n, f"{int(done)}/{self.n} cases")
        return self._wanted


class SweepRun:
    """Hands a sweep's cases to the runner in chunks and collects each chunk's outcomes as it finishes
    (in whatever order the workers finish them).

    A chunk whose worker died is run again one case per task, so the case that kills its worker
    fails alone and the others of its chunk succeed.
    """

    #: What :meth:`outcomes` gives for a chunk whose worker died: its cases go again one by one.
    RETRY = "retry"

    def __init__(self, service: JobService, job_id: str, cases: list[dict], attachments: dict, keep: bool,
                 futures: list):
        self.service, self.job_id, self.cases, self.keep = service, job_id, cases, keep
        self.attachments, self.futures = attachments, futures
        self.progress = SweepProgress(service.store, job_id, len(cases))
        self._done: queue.SimpleQueue = queue.SimpleQueue()  # (chunk, future) of each task that ended
        self.outstanding = 0  # tasks submitted whose outcomes are not collected yet

    def submit(self, chunk: range, report: bool):
        files = {self.cases[i]["case"]["bridge"].get("file") for i in chunk}
        on_progress = (lambda fraction, chunk=chunk: self.progress.report(chunk, fraction)) if report else None
        service = self.service
        # Its cases' stored results are held to the sweep's share of the disk budget (tasks.check_room).
        held = (tasks.within_allowance, service.disk.allowance(self.job_id), str(service.job_dir(self.job_id))) \
            if service.runner.shares_disk else ()
        future = service.runner.submit(
            *held, run_sweep_cases_task, [(i, self.cases[i]["case"]) for i in chunk],
            service.out_dir(self.job_id, "cases"), service.cache_dir,
            {f: self.attachments[f] for f in files if f in self.attachments} or None,
            service.limits.as_dict(), self.keep, on_progress=on_progress)
        self.futures.append(future)
        self.outstanding += 1
        future.add_done_callback(lambda f, chunk=chunk: self._done.put((chunk, f)))
        return future

    def next_done(self, timeout: float | None) -> tuple[range, object] | None:
        """The next task to end (waiting at most ``timeout`` s; None: for ever), or None on timeout."""
        try:
            found = self._done.get(timeout=timeout)
        except queue.Empty:
            return None
        self.outstanding -= 1
        return found

    def outcomes(self, chunk: range, future) -> list[tuple[dict | None, BaseException | None]] | str | None:
        """``(value, None)`` or ``(None, exception)`` per case of ``chunk``; None when dismissed;
        :data:`RETRY` when its worker died (its cases are then submitted again, one per task)."""
        service = self.service
        value, exc = service.outcome(future)
        if isinstance(exc, JobCancelled) or service.store.status(self.job_id) != "running":
            return None
        if isinstance(exc, WorkerDied) and len(chunk) > 1:
            log.warning("sweep %s: a worker died in cases %d-%d; running them one by one", self.job_id,
                        chunk.start, chunk.stop - 1)
            self.progress.forget(chunk)
            for i in chunk:
                self.submit(range(i, i + 1), report=False)
            return self.RETRY
        if exc is not None:
            return [(None, exc)] * len(chunk)
        if value.get("files"):
            tasks.store_files(value["files"], service.job_dir(self.job_id) / "cases")
        return [(payload, None) if kind == "ok" else (None, payload) for kind, payload in value["outcomes"]]


#: Shortest interval between two progress reports of a chunk of sweep cases (s): a report per case
#: would be a message (and, on Dask, a scheduler round trip) per case.
SWEEP_REPORT_S = 0.2


def run_sweep_cases_task(cases: list[tuple[int, dict]], out_dir: str | None, cache_dir: str | bool,
                         attachments: dict[str, bytes] | None = None, limits: dict | None = None,
                         keep_results: bool = False, progress=None) -> dict:
    """Several cases of a sweep in one task (one hand-over to a worker for many small cases).

    Each case is simulated and identified exactly as :func:`~app.jobs.simulation.run_case_task` does;
    a case that fails fails alone (its exception is its outcome; the others go on). With ``keep_results`` every case's
    result files (``<index>.json``, ``.npz``, ``.views.json``) are written under ``out_dir`` (or
    returned as files); without, only the summaries come back, and a case's full result is
    recomputed when it is asked for (:meth:`app.jobs.sweep.Sweep.case_result`).

    Returns
    -------
    dict
        ``{"outcomes": [("ok", {"summary": ...}) | ("error", exception), ...]}`` in the order of
        ``cases``, plus ``"files"`` (name → bytes) when results are kept and there is no ``out_dir``.
    """
    tasks.started(progress)
    outcomes, files = [], {}
    reported = time.monotonic()
    for done, (index, case_data) in enumerate(cases, start=1):
        file = case_data.get("bridge", {}).get("file")
        own = {file: attachments[file]} if attachments and file in attachments else None
        try:
            if keep_results:
                value = run_case_task(case_data, out_dir, cache_dir, f"{index:05d}", own, limits)
                files.update(value.pop("files", {}))
            else:
                value = {"summary": _case_summary(case_data, cache_dir, own, limits)}
            outcomes.append(("ok", value))
        except JobCancelled:
            raise
        except Exception as exc:  # noqa: BLE001 - one case's failure is that case's outcome
            outcomes.append(("error", _picklable(exc)))
        now = time.monotonic()
        if progress is not None and (done == len(cases) or now - reported >= SWEEP_REPORT_S):
            reported = now
            progress(done / len(cases))  # (raises JobCancelled once the sweep is no longer wanted)
    return {"outcomes": outcomes, **({"files": files} if files else {})}


def _case_summary(case_data: dict, cache_dir: str | bool, attachments: dict[str, bytes] | None,
                  limits: dict | None) -> dict:
    """What :func:`~app.jobs.simulation.run_case_task` reports for a case (the same numbers), without its
    result files."""
    with tasks.materialised(case_data, attachments) as data:
        return simulated(data, cache_dir, limits)[1].summary()
