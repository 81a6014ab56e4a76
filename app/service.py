"""The job service: the one place that turns requests into jobs, runs them and serves their results.

Routes and the CLI call this; it calls the engine only through :mod:`app.tasks`, on the runner's
workers (the web process validates and costs requests, and does nothing heavier). A job's life:
``accepted`` (stored) → ``running`` (a worker picked it up) → ``successful`` | ``failed`` (the error
text kept) | ``dismissed`` (cancelled by DELETE: its worker is stopped). Parameters are stored
with the job (compact JSON), so it can be rerun; results live under ``<data_dir>/jobs/<id>/``.
"""
from __future__ import annotations

import asyncio
import copy
import hashlib
import itertools
import json
import logging
import math
import os
import queue
import re
import shutil
import threading
import time
from collections import OrderedDict
from datetime import datetime, timedelta, timezone
from pathlib import Path

from pydantic import ValidationError

from core import presets
from core import CaseError, write_json_atomic

from . import budget, tasks
from .budget import Limits
from .errors import InputError
from .runner import JobCancelled, Runner, WorkerDied, make_runner
from .schemas import CaseSchema, StudyRequestSchema, SweepSchema, clean_loc
from .settings import Settings
from .store import JobRecord, JobStore

__all__ = ["CasePending", "CaseResultChanged", "CaseUnavailable", "InputError", "JobService", "ServiceUnavailable"]

log = logging.getLogger(__name__)

SWEEP_SCHEMA = "axleload.sweep/1"
#: The cases a sweep ran (in its job directory): what a case's result is recomputed from.
SWEEP_CASES_SCHEMA = "axleload.sweep-cases/1"
SWEEP_CASES_FILE = "cases.json"
#: Most cases of a sweep handed to a worker as one task, and the tasks aimed at per worker.
MAX_CHUNK = 64
CHUNKS_PER_WORKER = 4
#: Shortest interval between two progress writes of a sweep (s).
PROGRESS_WRITE_S = 0.25
#: Shortest interval between two writes of a running sweep's table (s): a finished chunk of cases
#: shows in ``result.json`` within this time (the dashboard polls a table every 1.5 s).
TABLE_WRITE_S = 1.0
#: Deepest JSON value accepted in a sweep grid (a grid value replaces one case-file field).
MAX_GRID_DEPTH = 8
#: Longest error text kept with a job or shown in a 422.
MAX_ERROR_CHARS = 600


class ServiceUnavailable(RuntimeError):
    """The work could not be done now (a worker died, or it took too long): a 503, try again."""


def _grid_error(paths: list[str], message: str) -> InputError:
    """An invalid sweep case, blamed on the grid entry when there is only one."""
    if len(paths) == 1:
        return InputError(f"grid.{paths[0]}", message, loc=("grid", paths[0]))
    return InputError("grid", message)


def _depth(value, limit: int) -> int:
    """Nesting depth of a JSON value, counted up to ``limit + 1`` (no recursion on deep input)."""
    stack, deepest = [(value, 1)], 0
    while stack:
        item, d = stack.pop()
        deepest = max(deepest, d)
        if deepest > limit:
            return deepest
        if isinstance(item, dict):
            stack.extend((v, d + 1) for v in item.values())
        elif isinstance(item, list):
            stack.extend((v, d + 1) for v in item)
    return deepest


def _short(value, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 1] + "…"


class Redactor:
    """Error texts without server paths or file contents.

    Paths inside the data directory are shown relative to it, any other absolute path as
    ``<path>``, and quoted excerpts (a cell of a file, say) longer than a few characters cut.
    """

    _QUOTED = re.compile(r"'([^'\n]{24,})'")
    _NOT_A_NUMBER = re.compile(r"could not convert string to float: (?:'[^'\n]*'|\"[^\"\n]*\"|\S*)")
    _ABS_PATH = re.compile(r"(?<![\w.])/(?:[\w.+-]+/)*[\w.+-]+")

    def __init__(self, *roots: Path):
        self.roots = sorted({str(r.resolve()) for r in roots} | {str(r) for r in roots}, key=len, reverse=True)

    def __call__(self, text: str) -> str:
        for root in self.roots:
            text = text.replace(root + "/", "").replace(root, ".")
        text = self._ABS_PATH.sub("<path>", text)
        text = self._QUOTED.sub(lambda m: "'" + m.group(1)[:20] + "…'", text)
        text = self._NOT_A_NUMBER.sub("a value is not a number", text)  # (the value is the file's content)
        return text if len(text) <= MAX_ERROR_CHARS else text[:MAX_ERROR_CHARS - 1] + "…"


def _error_text(exc: BaseException, redact=lambda s: s) -> str:
    """What a user is told about a failed job: the field and the reason, no class names or tracebacks."""
    if isinstance(exc, (CaseError, InputError)):
        return redact(f"{exc.field}: {exc.message}")
    if isinstance(exc, ValidationError):
        err = exc.errors()[0]
        return redact(f"{'.'.join(str(p) for p in clean_loc(err['loc']))}: {err['msg']}")
    if isinstance(exc, (ValueError, WorkerDied, ServiceUnavailable)):
        return redact(str(exc))
    if isinstance(exc, MemoryError):
        return "the worker ran out of memory"
    return redact(f"unexpected error in the worker ({str(exc) or type(exc).__name__}); the service log has "
                  "the details")


class _ResponseCache:
    """Least-recently-used cache of computed responses (bytes), bounded in entries and bytes."""

    def __init__(self, max_entries: int = 32, max_bytes: int = 256_000_000):
        self.max_entries, self.max_bytes = max_entries, max_bytes
        self._items: OrderedDict[str, bytes] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: str) -> bytes | None:
        with self._lock:
            data = self._items.get(key)
            if data is not None:
                self._items.move_to_end(key)
            return data

    def put(self, key: str, data: bytes) -> None:
        if len(data) > self.max_bytes:
            return
        with self._lock:
            self._items[key] = data
            self._items.move_to_end(key)
            while len(self._items) > self.max_entries or sum(map(len, self._items.values())) > self.max_bytes:
                self._items.popitem(last=False)


class CaseResultChanged(RuntimeError):
    """A sweep's case, recomputed on demand, no longer gives the numbers of the sweep's row: a 409."""


class CaseUnavailable(LookupError):
    """A sweep's case has no result to show (it failed, or was never run): a 404 saying why."""


class CasePending(CaseUnavailable):
    """A case of a running sweep that has not finished yet: a 409 (ask again once its row is done)."""


class _SweepTable:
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
        """The sweep stops here: the rows it did not finish become ``not_run`` (``reason`` says why)."""
        self.rows = [_not_run(r, reason) for r in self.rows]
        self.write()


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


class _SweepProgress:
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


class _SweepRun:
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
        self.progress = _SweepProgress(service.store, job_id, len(cases))
        self._done: queue.SimpleQueue = queue.SimpleQueue()  # (chunk, future) of each task that ended
        self.outstanding = 0  # tasks submitted whose outcomes are not collected yet

    def submit(self, chunk: range, report: bool):
        files = {self.cases[i]["case"]["bridge"].get("file") for i in chunk}
        on_progress = (lambda fraction, chunk=chunk: self.progress.report(chunk, fraction)) if report else None
        future = self.service.runner.submit(
            tasks.run_sweep_cases_task, [(i, self.cases[i]["case"]) for i in chunk],
            self.service._out_dir(self.job_id, "cases"), self.service.cache_dir,
            {f: self.attachments[f] for f in files if f in self.attachments} or None,
            self.service.limits.as_dict(), self.keep, on_progress=on_progress)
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
        value, exc = service._outcome(future)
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


class JobService:
    """Submit, watch, cancel and read jobs; run the plot computations of ``/api/bridges``."""

    def __init__(self, settings: Settings, store: JobStore | None = None, runner: Runner | None = None):
        settings.prepare()
        self.settings = settings
        self.limits = Limits.of(settings)
        self.store = store or JobStore(settings.resolved_database_url)
        interrupted = self.store.interrupt_unfinished()
        if interrupted:
            log.warning("%d job(s) from a previous run were interrupted and marked failed", len(interrupted))
        for job_id in interrupted:  # a sweep's table keeps the rows it finished; the others were not run
            close_sweep_table(settings.jobs_dir / job_id / "result.json",
                              "the service restarted before this case finished")
        self.runner = runner or make_runner(settings)
        # Plots for the dashboard get a worker of their own: they must not queue behind long jobs.
        self.plot_runner = self.runner if runner is not None or settings.executor == "dask" \
            else make_runner(settings, max_workers=1)
        self.redact = Redactor(settings.data_dir)
        self._futures: dict[str, object] = {}
        self._lock = threading.Lock()
        self._responses = _ResponseCache()
        self._case_locks: dict[tuple[str, int], threading.Lock] = {}  # sweep cases being recomputed
        self._stop = threading.Event()
        self.maintain()
        self._maintenance = threading.Thread(target=self._maintenance_loop, daemon=True, name="axleload-maintenance")
        self._maintenance.start()

    def close(self) -> None:
        self._stop.set()
        self.runner.shutdown()
        if self.plot_runner is not self.runner:
            self.plot_runner.shutdown()
        self._maintenance.join(timeout=5)
        self.store.checkpoint()
        self.store.dispose()

    # -- paths ----------------------------------------------------------------------------------
    def job_dir(self, job_id: str) -> Path:
        return self.settings.jobs_dir / job_id

    @property
    def cache_dir(self) -> str | bool:
        """The modes cache the workers use: the service's, or none for workers that cannot see it."""
        return str(self.settings.cache_dir) if self.runner.shares_disk else False

    @property
    def modes_dir(self) -> Path:
        """Where the service reads users' modes files from (``bridge.kind = "modal"``)."""
        return self.settings.data_dir / "modes"

    @property
    def models_dir(self) -> Path:
        """Where calibrated model files live (``identification.model.file`` over the API)."""
        return self.settings.data_dir / "models"

    def model_files(self) -> list[Path]:
        """The calibrated model files in :attr:`models_dir` (``*.json``; not the hidden files of a write)."""
        root = self.models_dir
        if not root.is_dir():
            return []
        return sorted(p for p in root.iterdir() if p.suffix.lower() == ".json" and not p.name.startswith(".")
                      and p.is_file())

    def confine_bridge(self, bridge, field: str = "bridge"):
        """A modal bridge's file, resolved inside :attr:`modes_dir`; any other path is refused.

        Over the web the client names the file, so it must not reach the rest of the server's disk.
        """
        file = getattr(bridge, "file", None)
        if file is None:
            return bridge
        root = self.modes_dir.resolve()
        path = (root / file).resolve()
        if root not in path.parents:  # (an absolute path inside it, as a stored job has, is fine)
            raise InputError(f"{field}.file", "must name a file inside the service's modes directory "
                             "(<data_dir>/modes), relative to it")
        if not path.is_file():
            raise InputError(f"{field}.file", f"no modes file {path.relative_to(root)} in the modes directory")
        return bridge.model_copy(update={"file": str(path)})

    def _confined(self, case: CaseSchema, prefix: str = "", touch: bool = True) -> CaseSchema:
        case = case.model_copy(update={"bridge": self.confine_bridge(case.bridge, f"{prefix}bridge")})
        model = None if case.identification is None else case.identification.model
        if model is None:
            return case
        update = {}
        if model.bridge is not None:
            update["bridge"] = self.confine_bridge(model.bridge, f"{prefix}identification.model.bridge")
        if model.file is not None:
            # A calibrated model file named over the web must lie in the service's models directory.
            root = self.models_dir.resolve()
            path = (root / model.file).resolve()
            if root not in path.parents:
                raise InputError(f"{prefix}identification.model.file", "must name a file inside the service's "
                                 "models directory (<data_dir>/models), relative to it")
            if not path.is_file():
                raise InputError(f"{prefix}identification.model.file",
                                 f"no calibrated model file {path.relative_to(root)} in the models directory")
            if touch:
                _touch(path)  # a model in use is kept by retention, which counts from its last use
            update["file"] = str(path)
        ident = case.identification.model_copy(update={"model": model.model_copy(update=update)})
        return case.model_copy(update={"identification": ident})

    def _attachments(self, case_data: dict) -> dict[str, bytes] | None:
        """A modes file's bytes, for workers that do not see the service's disk."""
        file = case_data.get("bridge", {}).get("file")
        if file is None or self.runner.shares_disk:
            return None
        path = Path(file)
        if path.stat().st_size > self.settings.max_modes_file_bytes:
            raise InputError("bridge.file", f"the modes file is over {self.settings.max_modes_file_bytes} bytes "
                             "(AXLELOAD_MAX_MODES_FILE_BYTES), too large to send to the cluster")
        return {file: path.read_bytes()}

    # -- submission -----------------------------------------------------------------------------
    def _params(self, params: dict, what: dict) -> str:
        """Parameters as compact JSON, refused over ``max_params_bytes`` (naming the largest part)."""
        text = json.dumps(params, separators=(",", ":"), allow_nan=False)
        if len(text) > self.settings.max_params_bytes:
            biggest = max(what, key=lambda k: len(json.dumps(what[k], separators=(",", ":"))))
            raise InputError(biggest, f"the parameters are {len(text):,} bytes as compact JSON, over the limit of "
                             f"{self.settings.max_params_bytes:,} (AXLELOAD_MAX_PARAMS_BYTES); this is their "
                             "largest part")
        return text

    def check_case(self, case: CaseSchema, prefix: str = "", touch: bool = True) -> CaseSchema:
        """A case confined and costed (raises :class:`InputError`); returns it with its file resolved.

        ``touch=False``: only check (``POST /api/cases/resolve``): a calibrated model file it names is
        not marked as used, which would keep it from retention.
        """
        case = self._confined(case, prefix, touch)
        budget.check_case(case, self.limits, prefix=prefix)
        return case

    def submit_case(self, case: CaseSchema) -> JobRecord:
        case = self.check_case(case)
        data = case.model_dump(mode="json")
        attachments = self._attachments(data)
        job = self.store.create("simulate", self._params({"case": data}, data))
        self._launch(job.id, tasks.run_case_task, data, self._out_dir(job.id), self.cache_dir, "result",
                     attachments, self.limits.as_dict())
        return job

    def submit_identify(self, case: CaseSchema, csv_text: str) -> JobRecord:
        if case.identification is None:
            raise InputError("case.identification", "an 'identification' block is needed")
        if case.identification.inertia == "full":
            raise InputError("case.identification.inertia", "'full' needs the whole bridge's accelerations, which "
                             "measured data does not have; use 'sensors' or 'none'")
        case = self._confined(case, "case.")
        budget.check_case(case, self.limits, prefix="case.")
        data = case.model_dump(mode="json")
        attachments = self._attachments(data)
        job = self.store.create("identify", self._params({"case": data}, {"case": data}))
        directory = self.job_dir(job.id)
        directory.mkdir(parents=True, exist_ok=True)
        (directory / "measurements.csv").write_text(csv_text, encoding="utf-8")  # kept so the job can be rerun
        self._launch(job.id, tasks.run_identify_task, data, csv_text, self._out_dir(job.id), self.cache_dir,
                     attachments)
        return job

    def submit_calibration(self, case: CaseSchema, csv_text: str | None = None) -> JobRecord:
        """A calibration job: the case's vehicles simulated alone, or ``csv_text``, their measured crossing."""
        if case.identification is None:
            raise InputError("identification", "calibration needs an 'identification' block")
        if case.identification.model is not None and case.identification.model.file is not None:
            raise InputError("identification.model.file", "calibrate a model specification, not a file")
        case = self._confined(case) if csv_text is not None else self.check_case(case)
        data = case.model_dump(mode="json")
        job = self.store.create("calibrate", self._params({"case": data, "measured": csv_text is not None}, data))
        if csv_text is not None:
            directory = self.job_dir(job.id)
            directory.mkdir(parents=True, exist_ok=True)
            (directory / "measurements.csv").write_text(csv_text, encoding="utf-8")  # kept for a rerun
        self._launch(job.id, tasks.run_calibrate_task, data, self._out_dir(job.id), self.cache_dir, csv_text)
        return job

    def submit_study(self, request: StudyRequestSchema) -> JobRecord:
        if request.case is not None:
            request = request.model_copy(update={"case": self.check_case(request.case, "case.")})
        data = request.model_dump(mode="json")
        job = self.store.create("study", self._params({"study": data}, data))
        self._launch(job.id, tasks.run_study_task, data, self._out_dir(job.id), self.cache_dir)
        return job

    def submit_sweep(self, sweep: SweepSchema) -> JobRecord:
        self.runner.prestart(tasks.preload)  # the workers start (and import) while the grid is expanded
        cases = self.expand_sweep(sweep)
        data = sweep.model_dump(mode="json")
        job = self.store.create("sweep", self._params({"sweep": data, "n_cases": len(cases)}, data))
        thread = threading.Thread(target=self._run_sweep, args=(job.id, sweep, cases), daemon=True,
                                  name=f"sweep-{job.id[:8]}")
        thread.start()
        return job

    def submit_table2(self, seeds: list[int]) -> JobRecord:
        """The paper's Table 2 reproduced, as one job (the dashboard's paper view)."""
        job = self.store.create("table2", {"seeds": list(seeds)})
        self._launch(job.id, tasks.run_table2_task, list(seeds), self._out_dir(job.id))
        return job

    def rerun(self, job_id: str) -> JobRecord:
        job = self._require(job_id, params=True)
        if job.kind == "table2":
            return self.submit_table2(job.params["seeds"])
        if job.kind == "simulate":
            return self.submit_case(CaseSchema.model_validate(job.params["case"]))
        if job.kind == "sweep":
            return self.submit_sweep(SweepSchema.model_validate(job.params["sweep"]))
        if job.kind == "calibrate":
            measured = self.job_dir(job_id) / "measurements.csv"
            return self.submit_calibration(CaseSchema.model_validate(job.params["case"]),
                                           measured.read_text(encoding="utf-8") if job.params.get("measured")
                                           else None)
        if job.kind == "study":
            return self.submit_study(StudyRequestSchema.model_validate(job.params["study"]))
        if job.kind == "identify":
            csv_text = (self.job_dir(job_id) / "measurements.csv").read_text(encoding="utf-8")
            return self.submit_identify(CaseSchema.model_validate(job.params["case"]), csv_text)
        raise InputError("kind", f"a {job.kind!r} job cannot be rerun")

    def _out_dir(self, job_id: str, sub: str | None = None) -> str | None:
        if not self.runner.shares_disk:
            return None  # the result comes back through the runner and is stored here
        directory = self.job_dir(job_id)
        return str(directory / sub if sub else directory)

    def _progress(self, job_id: str):
        """The service-side progress callback of a job: marks it running, records progress, says if wanted."""
        state = {"started": False}

        def on_progress(fraction: float) -> bool:
            if not state["started"]:
                state["started"] = True
                if not self.store.mark_running(job_id):
                    return self.store.status(job_id) == "running"
                if fraction <= 0.0:
                    return True
            return self.store.set_progress(job_id, 100.0 * fraction)

        return on_progress

    def _launch(self, job_id: str, fn, *args) -> None:
        future = self.runner.submit(fn, *args, on_progress=self._progress(job_id))
        with self._lock:
            self._futures[job_id] = future
        future.add_done_callback(lambda f, job_id=job_id: self._on_done(job_id, f))

    @staticmethod
    def _outcome(future) -> tuple[object, BaseException | None]:
        try:
            if future.cancelled():
                return None, JobCancelled()
            exc = future.exception()
        except Exception as err:  # noqa: BLE001 - a Dask future of a lost worker, for one
            return None, err
        return (None, exc) if exc is not None else (future.result(), None)

    def _on_done(self, job_id: str, future) -> None:
        with self._lock:
            self._futures.pop(job_id, None)
        value, exc = self._outcome(future)
        if exc is None:
            try:
                if value.get("files"):
                    tasks.store_files(value["files"], self.job_dir(job_id))
            except OSError as err:
                exc = err
        if exc is None:
            if not self.store.finish(job_id, "successful", "done", summary=value["summary"]):
                # Dismissed (or deleted) while the worker was writing: its files are not wanted.
                self._discard_results(job_id)
        elif isinstance(exc, JobCancelled):
            self.store.finish(job_id, "dismissed", "dismissed by the user")  # no-op if already dismissed
        else:
            log.info("job %s failed: %s", job_id, exc, exc_info=not isinstance(exc, (ValueError, WorkerDied)))
            self.store.finish(job_id, "failed", "failed", error=_error_text(exc, self.redact))

    def _discard_results(self, job_id: str) -> None:
        status = self.store.status(job_id)
        if status is None:
            shutil.rmtree(self.job_dir(job_id), ignore_errors=True)
        elif status == "dismissed":
            for suffix in ("json", "npz"):
                self.result_file(job_id, suffix).unlink(missing_ok=True)

    # -- sweeps ---------------------------------------------------------------------------------
    def expand_sweep(self, sweep: SweepSchema) -> list[dict]:
        """Every case of a sweep's grid (a Cartesian product), validated, confined and costed.

        Errors name the grid entry (or the base when the base itself is at fault).
        """
        paths = list(sweep.grid)
        values = [sweep.grid[p] for p in paths]
        n = 1
        for v in values:
            n *= len(v)
        seeds = sweep.seeds or [None]
        n *= len(seeds)
        if n > self.settings.max_sweep_cases:
            raise InputError("grid", f"{n} cases exceed the limit of {self.settings.max_sweep_cases} "
                                     "(AXLELOAD_MAX_SWEEP_CASES)")
        for path, vals in zip(paths, values):
            if any(_depth(v, MAX_GRID_DEPTH) > MAX_GRID_DEPTH for v in vals):
                raise InputError(f"grid.{path}", f"a value is nested deeper than {MAX_GRID_DEPTH} levels",
                                 loc=("grid", path))
        base = sweep.base.model_dump(mode="json")
        cases = []
        for combo in itertools.product(*values):
            for seed in seeds:
                case = copy.deepcopy(base)
                for path, value in zip(paths, combo):
                    try:
                        presets.set_path(case, path, value, strict=True)
                    except (KeyError, IndexError, ValueError, TypeError, AttributeError):
                        raise InputError(f"grid.{path}", "this path does not exist in the base case",
                                         loc=("grid", path)) from None
                if seed is not None:
                    case.setdefault("road", {})["seed"] = seed
                    if case.get("identification") is not None:
                        case["identification"].setdefault("noise", {})["seed"] = seed
                label = ", ".join(f"{p}={_short(v)}" for p, v in zip(paths, combo))
                try:
                    model = CaseSchema.model_validate(case)
                except ValidationError as exc:
                    err = exc.errors()[0]
                    where = ".".join(str(p) for p in clean_loc(err["loc"]))
                    raise _grid_error(paths, f"case ({label}) is invalid: {where}: {err['msg']}") from None
                try:
                    # Confinement and costs apply to every expanded case: a grid may change the file.
                    model = self.check_case(model)
                except InputError as exc:
                    if exc.field == "bridge.file" and not any(p.startswith("bridge") for p in paths):
                        raise InputError("base.bridge.file", exc.message) from None
                    raise _grid_error(paths, f"case ({label}) is invalid: {exc.field}: {exc.message}") from None
                cases.append({"values": dict(zip(paths, combo)) | ({"seed": seed} if seed is not None else {}),
                              "case": model.model_dump(mode="json")})
        return cases

    def _run_sweep(self, job_id: str, sweep: SweepSchema, cases: list[dict]) -> None:
        store = self.store
        directory = self.job_dir(job_id)
        keep = sweep.case_results == "stored"
        futures: list = []
        table: _SweepTable | None = None
        stopped: str | None = None  # why the sweep stopped before its end (its table is then closed)
        try:
            if store.status(job_id) != "accepted":
                return  # dismissed (or deleted) before it started
            # What each case ran, so that a case's full result can be recomputed when it is asked for.
            write_json_atomic({"schema": SWEEP_CASES_SCHEMA, "cases": [c["case"] for c in cases]},
                              directory / SWEEP_CASES_FILE)
            # The table, every row pending, before the sweep is marked running: a running sweep
            # always has its table to read (kept up to date as it goes on).
            table = _SweepTable(self.result_file(job_id), list(sweep.grid) + (["seed"] if sweep.seeds else []),
                                cases)
            table.write()
            if not store.mark_running(job_id):
                stopped = "the sweep was dismissed before it started"
                return
            # Modes once per distinct bridge, into the shared disk cache, before the cases fan out
            # (on a worker: an eigen-solve does not belong in the web process).
            if self.runner.shares_disk:
                bridges = {json.dumps(c["case"]["bridge"], sort_keys=True): c["case"] for c in cases}
                warm = [self.runner.submit(tasks.warm_modes, case, self.cache_dir) for case in bridges.values()]
                with self._lock:
                    self._futures[job_id] = warm
                for fut in warm:
                    self._outcome(fut)  # a bridge that cannot be built fails its cases, each saying why
            if store.status(job_id) != "running":
                stopped = "the sweep was dismissed before this case finished"
                return
            attachments = {}
            for c in cases:
                attachments.update(self._attachments(c["case"]) or {})
            sweep_run = _SweepRun(self, job_id, cases, attachments, keep, futures)
            chunks = sweep_chunks(len(cases), self.runner.workers)
            for chunk in chunks:
                sweep_run.submit(chunk, report=True)
            with self._lock:
                self._futures[job_id] = futures  # (retries join this list: a cancel reaches them too)
            while sweep_run.outstanding:
                ended = sweep_run.next_done(table.wait_s())
                if ended is None:  # rows finished since the last write are due on disk
                    table.write()
                    continue
                chunk, fut = ended
                outcomes = sweep_run.outcomes(chunk, fut)
                if outcomes is None:
                    stopped = "the sweep was dismissed before this case finished"
                    return
                if outcomes is sweep_run.RETRY:
                    continue
                for i, (value, exc) in zip(chunk, outcomes):
                    row = {"index": i, "values": cases[i]["values"]}
                    if exc is None:
                        table.put(i, {**row, "status": "successful", **value["summary"],
                                      "result": f"/api/jobs/{job_id}/cases/{i}"})
                    else:
                        table.put(i, {**row, "status": "failed", "error": _error_text(exc, self.redact)})
                if not sweep_run.progress.finished(chunk):
                    stopped = "the sweep was dismissed before this case finished"
                    return
                if table.wait_s() == 0.0:
                    table.write()
            table.write()  # complete
            rows = table.rows
            failed = [r for r in rows if r["status"] == "failed"]
            summary = {"n_cases": len(cases), "failed": len(failed)}
            message = f"{len(cases) - len(failed)}/{len(cases)} cases successful"
            if failed:
                # Not successful: the table (kept, at the result link) says which cases failed and why.
                store.finish(job_id, "failed", message, summary=summary,
                             error=f"{len(failed)} of {len(cases)} cases failed (first, case {failed[0]['index']}: "
                                   f"{failed[0]['error']}); the result table lists every case")
            else:
                store.finish(job_id, "successful", message, summary=summary)
        except Exception as exc:  # noqa: BLE001
            log.exception("sweep %s failed", job_id)
            error = _error_text(exc, self.redact)
            stopped = f"the sweep failed before this case finished: {error}"
            self._close_table(job_id, table, stopped)
            stopped = None
            store.finish(job_id, "failed", "failed", error=error)
        finally:
            for fut in list(futures):
                if not fut.done():
                    self.runner.cancel(fut)
            with self._lock:
                self._futures.pop(job_id, None)
            if stopped is not None:
                self._close_table(job_id, table, stopped)

    def _close_table(self, job_id: str, table: _SweepTable | None, reason: str) -> None:
        """A sweep that stops early keeps the rows it finished (unless the job is gone: deleted)."""
        if table is None or self.store.status(job_id) is None:
            return
        try:
            table.close(reason)
        except OSError as exc:
            log.warning("sweep %s: could not write its table: %s", job_id, exc)

    def case_result(self, job_id: str, index: int) -> Path:
        """The result file (JSON; the NPZ and the record views beside it) of one finished case of a sweep.

        A sweep that did not keep its cases' results (``case_results = "on_demand"``) has the case
        run again, on a worker, the first time it is asked for; its files are then kept. The run is
        the same case with the same seeds, so it reproduces the sweep's numbers; it is checked
        against the sweep's row, and refused if the engine now gives different numbers.

        A case of a running sweep can be opened as soon as its row is in the sweep's table.

        Raises
        ------
        KeyError
            The sweep has no case ``index`` (or no table yet).
        CasePending
            The sweep is running and case ``index`` has not finished yet.
        CaseUnavailable
            Case ``index`` failed, or was not run (the sweep stopped before it).
        CaseResultChanged
            The case's summary now differs from the sweep's row (the engine changed since).
        ServiceUnavailable
            The worker died, or the run took longer than ``modal_timeout_s``.
        """
        path = self.case_result_file(job_id, index)
        if path.is_file():  # (kept: written by its worker once the case had finished)
            return path
        directory = self.job_dir(job_id)
        try:
            table = json.loads(self.result_file(job_id).read_text())
            row = table["rows"][index]
        except (OSError, ValueError, KeyError, IndexError, TypeError):
            raise KeyError(index) from None
        if index < 0:
            raise KeyError(index)
        status = row.get("status")
        if status == "pending":
            if self.store.status(job_id) in ("accepted", "running"):
                raise CasePending(f"case {index} of sweep {job_id} has not finished yet ({table.get('n_done')} of "
                                  f"{table.get('n_cases')} cases done); ask again once its row in the sweep's "
                                  "table is no longer pending")
            raise CaseUnavailable(f"case {index} of sweep {job_id} was not run: the sweep stopped before it")
        if status == "not_run":
            raise CaseUnavailable(f"case {index} of sweep {job_id} was not run: {row.get('reason')}")
        if status == "failed":
            raise CaseUnavailable(f"case {index} of sweep {job_id} failed: {row.get('error')}")
        if status != "successful":
            raise KeyError(index)
        with self._lock:
            lock = self._case_locks.setdefault((job_id, index), threading.Lock())
        try:
            with lock:  # two requests for the same case: one run
                if path.is_file():
                    return path
                try:
                    case = json.loads((directory / SWEEP_CASES_FILE).read_text())["cases"][index]
                except (OSError, ValueError, KeyError, IndexError):
                    raise KeyError(index) from None
                out_dir = self._out_dir(job_id, "cases")
                future = self.plot_runner.submit(tasks.run_case_task, case, out_dir, self.cache_dir, f"{index:05d}",
                                                 self._attachments(case), self.limits.as_dict())
                try:
                    future.result(timeout=self.settings.modal_timeout_s)
                except Exception:  # noqa: BLE001 - sorted out below
                    pass
                if not future.done():
                    self.plot_runner.cancel(future)
                    raise ServiceUnavailable(f"recomputing case {index} took longer than "
                                             f"{self.settings.modal_timeout_s:g} s (AXLELOAD_MODAL_TIMEOUT_S)")
                value, exc = self._outcome(future)
                if isinstance(exc, (WorkerDied, JobCancelled)):
                    raise ServiceUnavailable(f"case {index} could not be recomputed: {exc}")
                if exc is not None:
                    raise CaseResultChanged(f"case {index} now fails ({_error_text(exc, self.redact)}); "
                                            "rerun the sweep")
                if value.get("files"):
                    tasks.store_files(value["files"], directory / "cases")
                if not same_numbers(value["summary"], {k: row.get(k) for k in value["summary"]}):
                    for suffix in ("json", "npz", "views.json"):
                        self.case_result_file(job_id, index, suffix).unlink(missing_ok=True)
                    raise CaseResultChanged(f"case {index} gives different numbers now than when the sweep ran "
                                            "(the engine has changed since); rerun the sweep to see its results")
        finally:
            with self._lock:
                self._case_locks.pop((job_id, index), None)
        return path

    # -- plots of a bridge (computed on a worker, cached) ----------------------------------------
    def _cache_key(self, kind: str, request: dict) -> str:
        file = request.get("bridge", {}).get("file")
        token = None
        if file is not None:
            st = Path(file).stat()
            token = [st.st_size, st.st_mtime_ns]  # a file edited in place is a new entry
        text = json.dumps({"kind": kind, "request": request, "file": token}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()

    async def compute(self, kind: str, request: dict, fn, *args, is_disconnected=None) -> bytes:
        """Run a plot computation on a worker and return its JSON; cached by request.

        Raises :class:`ServiceUnavailable` after ``modal_timeout_s``, and cancels the work when the
        client goes away (``is_disconnected``: an async callable).
        """
        key = self._cache_key(kind, request)
        cached = self._responses.get(key)
        if cached is not None:
            return cached
        attachments = self._attachments(request)
        future = self.plot_runner.submit(fn, *args, self.cache_dir, attachments)
        loop = asyncio.get_running_loop()
        done = loop.create_future()
        future.add_done_callback(lambda f: loop.call_soon_threadsafe(lambda: done.done() or done.set_result(None)))
        deadline = time.monotonic() + self.settings.modal_timeout_s
        try:
            while not done.done():
                await asyncio.wait([done], timeout=0.25)
                if time.monotonic() > deadline:
                    raise ServiceUnavailable(f"the computation took longer than {self.settings.modal_timeout_s:g} s "
                                             "(AXLELOAD_MODAL_TIMEOUT_S); use a coarser mesh or grid")
                if is_disconnected is not None and not done.done() and await is_disconnected():
                    raise asyncio.CancelledError()
        except BaseException:
            self.plot_runner.cancel(future)
            raise
        value, exc = self._outcome(future)
        if isinstance(exc, WorkerDied):
            raise ServiceUnavailable(str(exc))
        if exc is not None:
            raise exc
        data = value
        self._responses.put(key, data)
        return data

    def plot_limits(self, bridge, n_points: int) -> None:
        """The costs of a ``/api/bridges`` request, before any work."""
        budget.check_bridge(bridge, self.limits)
        budget.check_grid(n_points, getattr(bridge, "n_modes", None), self.limits)

    # -- reading --------------------------------------------------------------------------------
    def get(self, job_id: str, params: bool = False) -> JobRecord | None:
        return self.store.get(job_id, params=params)

    def _require(self, job_id: str, params: bool = False) -> JobRecord:
        job = self.store.get(job_id, params=params)
        if job is None:
            raise KeyError(job_id)
        return job

    def list(self, offset: int = 0, limit: int = 50, status: str | None = None):
        return self.store.list(offset=offset, limit=min(limit, self.settings.page_size_limit), status=status)

    def result_file(self, job_id: str, suffix: str = "json") -> Path:
        return self.job_dir(job_id) / f"result.{suffix}"

    def case_result_file(self, job_id: str, index: int, suffix: str = "json") -> Path:
        return self.job_dir(job_id) / "cases" / f"{index:05d}.{suffix}"

    # -- cancel / delete ------------------------------------------------------------------------
    def delete(self, job_id: str) -> tuple[str, JobRecord]:
        """Cancel an unfinished job (→ dismissed, its worker stopped) or delete a finished one."""
        job = self._require(job_id)
        # finish() only moves an unfinished job; if it finished meanwhile, it is deleted instead.
        if not job.finished and self.store.finish(job_id, "dismissed", "dismissed by the user"):
            with self._lock:
                pending = self._futures.get(job_id)
            for f in pending if isinstance(pending, list) else [pending] if pending is not None else []:
                self.runner.cancel(f)
            return "dismissed", self.store.get(job_id)
        job = self._require(job_id)
        self.store.delete(job_id)
        shutil.rmtree(self.job_dir(job_id), ignore_errors=True)
        return "deleted", job

    # -- storage upkeep -------------------------------------------------------------------------
    def _maintenance_loop(self) -> None:
        while not self._stop.wait(self.settings.maintenance_interval_s):
            try:
                self.maintain()
            except Exception:  # noqa: BLE001 - upkeep must never stop the service
                log.exception("storage upkeep failed")

    def maintain(self) -> dict:
        """Retention (jobs, calibrated model files), the modes-cache cap, stray job directories and the
        SQLite WAL; returns counts."""
        removed = models = 0
        if self.settings.retention_days is not None:
            before = datetime.now(timezone.utc) - timedelta(days=self.settings.retention_days)
            for job_id in self.store.finished_before(before):
                self.store.delete(job_id)
                shutil.rmtree(self.job_dir(job_id), ignore_errors=True)
                removed += 1
            models = self._expire_models(before.timestamp())
        strays = 0
        if self.settings.jobs_dir.is_dir():
            names = [p.name for p in self.settings.jobs_dir.iterdir() if p.is_dir()]
            known = self.store.existing(names)
            for name in names:
                # A directory of no job (its record deleted while a worker was writing): its uploads go too.
                if name not in known and time.time() - (self.settings.jobs_dir / name).stat().st_mtime > 60:
                    shutil.rmtree(self.settings.jobs_dir / name, ignore_errors=True)
                    strays += 1
        evicted = evict_lru(self.settings.cache_dir, self.settings.modes_cache_bytes)
        self.store.checkpoint()
        if removed or models or strays or evicted:
            log.info("upkeep: %d expired job(s), %d expired model file(s), %d stray folder(s), %d cache entr(ies) "
                     "removed", removed, models, strays, evicted)
        return {"expired": removed, "expired_models": models, "strays": strays, "evicted": evicted}

    def _expire_models(self, before_s: float) -> int:
        """Delete the calibrated model files last saved or named by a job before ``before_s`` (epoch s)."""
        removed = 0
        for path in self.model_files():
            try:
                if path.stat().st_mtime < before_s:
                    path.unlink()
                    removed += 1
            except FileNotFoundError:  # deleted meanwhile
                continue
        return removed


def _touch(path: Path) -> None:
    """Mark a file as used now (its modification time), if it exists and may be touched."""
    try:
        os.utime(path)
    except OSError:  # missing (the worker says so) or read-only: nothing to refresh
        pass


def evict_lru(directory: Path, max_bytes: int) -> int:
    """Delete the least recently used ``*.npz`` entries until the directory holds at most ``max_bytes``.

    Recency is the file's modification time: workers touch an entry each time they use it.
    """
    if not directory.is_dir():
        return 0
    entries = []
    for path in directory.glob("*.npz"):
        try:
            st = path.stat()
        except FileNotFoundError:
            continue
        entries.append((st.st_mtime, st.st_size, path))
    total = sum(size for _, size, _ in entries)
    evicted = 0
    for _, size, path in sorted(entries, key=lambda e: e[0]):
        if total <= max_bytes:
            break
        path.unlink(missing_ok=True)
        total -= size
        evicted += 1
    return evicted
