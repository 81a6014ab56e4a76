"""The job service: the one place that turns requests into jobs, runs them and serves their results.

Routes and the CLI call this; it calls the engine only through the work of each kind of job
(:mod:`app.jobs`: one module per kind, registered by name), on the runner's workers (the web
process validates and costs requests, and does nothing heavier). The service keeps what every kind
shares: the job store, the runners, launching work and recording its progress and end, cancelling
and deleting, confining and costing cases, the plots of ``/api/bridges``, and storage upkeep. A
job's life: ``accepted`` (stored) → ``running`` (a worker picked it up) → ``successful`` |
``failed`` (the error text kept) | ``dismissed`` (cancelled by DELETE: its worker is stopped).
Parameters are stored with the job (compact JSON), so it can be rerun; results live under
``<data_dir>/jobs/<id>/``.
"""
from __future__ import annotations

import asyncio
import hashlib
import json
import logging
import os
import shutil
import threading
import time
from collections import OrderedDict
from datetime import datetime, timedelta, timezone
from pathlib import Path

from . import budget, jobs, tasks
from .budget import Limits
from .disk import DiskBudget, evict_lru
from .errors import FilesMissing, InputError, OutputOverBudget, QueueFull, Redactor, ServiceUnavailable, error_text
from .quotas import CLIENT, ClientQueues
from .runner import JobCancelled, Runner, WorkerDied, make_runner
from .schemas import CaseSchema
from .settings import Settings
from .store import HEARTBEAT_S, SHUTDOWN_MESSAGE, JobRecord, JobStore

__all__ = ["InputError", "JobService", "ServiceUnavailable"]

log = logging.getLogger(__name__)
#: What a job a shutdown interrupted says (its error).
SHUTDOWN_ERROR = ("the service was shut down before this job finished; it is requeued when the service starts "
                  "again with AXLELOAD_REQUEUE_INTERRUPTED set, else resubmit it")
#: Age (s) past which a temporary file of an unfinished write is removed while other services may be writing.
TEMP_AGE_S = 3600.0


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


class JobService:
    """Submit, watch, cancel and read jobs; run the plot computations of ``/api/bridges``.

    ``kinds`` holds one instance of every registered kind of job (:func:`app.jobs.registered`), bound
    to this service: :meth:`submit` hands a request to its kind.
    """

    def __init__(self, settings: Settings, store: JobStore | None = None, runner: Runner | None = None):
        settings.prepare()
        self.settings = settings
        self.limits = Limits.of(settings)
        self.store = store or JobStore(settings.resolved_database_url)
        self.kinds: dict[str, jobs.JobKind] = {name: kind(self) for name, kind in jobs.registered().items()}
        self.closing = False
        self.disk = DiskBudget(self)
        self.client_queues = ClientQueues(self.store, settings.max_queued_per_client)
        others = self._fail_orphans()
        # Temporary files of writes that never ended (a killed worker, a shutdown mid-write): all of them
        # when no other live service shares the data, else those older than any write takes.
        self.sweep_temporary(0.0 if not others else TEMP_AGE_S)
        self.runner = runner or make_runner(settings)
        # Plots for the dashboard get a worker of their own: they must not queue behind long jobs.
        self.plot_runner = self.runner if runner is not None or settings.executor == "dask" \
            else make_runner(settings, max_workers=1)
        self.redact = Redactor(settings.data_dir)
        self._futures: dict[str, object] = {}
        self._lock = threading.Lock()
        self._responses = _ResponseCache()
        self._stop = threading.Event()
        self.maintain()
        if settings.requeue_interrupted:
            self.requeue_interrupted()
        self._maintenance = threading.Thread(target=self._maintenance_loop, daemon=True, name="axleload-maintenance")
        self._maintenance.start()

    def close(self) -> None:
        """Shut down: the queued and running jobs are failed, saying so (:data:`SHUTDOWN_MESSAGE`; requeued at
        the next start with ``AXLELOAD_REQUEUE_INTERRUPTED``), then the workers are stopped."""
        self._stop.set()
        self.closing = True
        interrupted = self.store.interrupt_own(SHUTDOWN_MESSAGE, SHUTDOWN_ERROR)
        if interrupted:
            log.warning("shutdown: %d queued or running job(s) marked failed (%s)", len(interrupted), SHUTDOWN_MESSAGE)
        self.runner.shutdown()  # the running work stops (on every executor), the queued is dropped
        if self.plot_runner is not self.runner:
            self.plot_runner.shutdown()
        for kind in self.kinds.values():
            kind.close()
        self._closed_kinds(interrupted)
        self._maintenance.join(timeout=5)
        self.store.checkpoint()
        self.store.dispose()

    # -- interrupted jobs -------------------------------------------------------------------------
    def _fail_orphans(self) -> bool:
        """Fail the unfinished jobs of services that are gone; returns whether another live service
        still has unfinished jobs in this store."""
        interrupted = self.store.interrupt_unfinished()
        if interrupted:
            log.warning("%d job(s) of a service that is gone were interrupted and marked failed", len(interrupted))
        self._closed_kinds(interrupted)
        return self.store.others_unfinished()

    def _closed_kinds(self, job_ids: list[str]) -> None:
        """Let each interrupted job's kind close what it keeps (a sweep's table)."""
        for job_id in job_ids:
            job = self.store.get(job_id)
            if job is not None and job.kind in self.kinds:
                try:
                    self.kinds[job.kind].interrupted(job_id)
                except OSError as exc:
                    log.warning("job %s: could not close its files: %s", job_id, exc)

    def requeue_interrupted(self) -> list[tuple[str, str]]:
        """Submit again every job a shutdown or restart interrupted (``AXLELOAD_REQUEUE_INTERRUPTED``):
        (old id, new id) pairs; the old job's message says where it went, or why it could not."""
        done = []
        for job_id in self.store.interrupted_jobs():
            if not self.store.claim_requeue(job_id, "interrupted; being requeued"):
                continue  # another service took it
            try:
                new = self.rerun(job_id)
            except (InputError, FilesMissing, QueueFull, KeyError, OSError) as exc:
                self.store.update(job_id, message=f"interrupted; not requeued: {error_text(exc, self.redact)}"[:500])
                continue
            self.store.update(job_id, message=f"interrupted; requeued as job {new.id}")
            done.append((job_id, new.id))
        if done:
            log.warning("requeued %d interrupted job(s)", len(done))
        return done

    def sweep_temporary(self, older_than_s: float) -> int:
        """Remove the temporary files of writes that never finished (``.<name>.*.tmp`` of an atomic write,
        ``.upload-*`` of an upload) under the data directory, not following links; returns how many."""
        removed, now = 0, time.time()
        for top, dirs, files in os.walk(self.settings.data_dir):
            for name in files:
                if not (name.startswith(".") and name.endswith(".tmp") or name.startswith(".upload-")):
                    continue
                path = Path(top) / name
                try:
                    if now - path.lstat().st_mtime >= older_than_s:
                        path.unlink()
                        removed += 1
                except OSError:  # gone meanwhile, or not ours to remove
                    continue
        if removed:
            log.info("removed %d temporary file(s) of unfinished writes", removed)
        return removed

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
        path = confine_path(self.modes_dir, file, f"{field}.file", "modes file", "modes")
        return bridge.model_copy(update={"file": str(path)})

    def confined(self, case: CaseSchema, prefix: str = "", touch: bool = True) -> CaseSchema:
        """A case whose files (modes file, calibrated model file) are resolved inside the service's
        directories (:meth:`confine_bridge`); not costed."""
        case = case.model_copy(update={"bridge": self.confine_bridge(case.bridge, f"{prefix}bridge")})
        model = None if case.identification is None else case.identification.model
        if model is None:
            return case
        update = {}
        if model.bridge is not None:
            update["bridge"] = self.confine_bridge(model.bridge, f"{prefix}identification.model.bridge")
        if model.file is not None:
            # A calibrated model file named over the web must lie in the service's models directory.
            path = confine_path(self.models_dir, model.file, f"{prefix}identification.model.file",
                                "calibrated model file", "models")
            if touch:
                _touch(path)  # a model in use is kept by retention, which counts from its last use
            update["file"] = str(path)
        ident = case.identification.model_copy(update={"model": model.model_copy(update=update)})
        return case.model_copy(update={"identification": ident})

    def attachments(self, case_data: dict) -> dict[str, bytes] | None:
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
    def params_text(self, params: dict, what: dict) -> str:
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
        case = self.confined(case, prefix, touch)
        budget.check_case(case, self.limits, prefix=prefix)
        return case

    def check_queue(self) -> None:
        """Refuse a new job while ``max_queued_jobs`` wait for a worker, or the request's client has
        ``max_queued_per_client`` waiting (:class:`QueueFull`, a 429)."""
        self.client_queues.check(CLIENT.get())
        waiting = self.store.count("accepted")
        if waiting >= self.settings.max_queued_jobs:
            raise QueueFull(f"{waiting} jobs are waiting to run, the limit (AXLELOAD_MAX_QUEUED_JOBS) is "
                            f"{self.settings.max_queued_jobs}; submit again later")

    def admit(self, kind: str, params_text: str, output_bytes: int) -> JobRecord:
        """Store a new job of ``kind`` once the queue (:meth:`check_queue`) and the disk budget
        (:class:`~app.disk.DiskBudget`, its output estimated at ``output_bytes``) have room for it."""
        self.check_queue()
        self.disk.admit(output_bytes)
        job = self.store.create(kind, params_text)
        self.disk.hold(job.id, output_bytes)
        self.client_queues.add(CLIENT.get(), job.id)
        return job

    def kind(self, name: str) -> jobs.JobKind:
        """The kind of job called ``name`` (as stored with each job); KeyError if there is none."""
        return self.kinds[name]

    def submit(self, kind: str, *request) -> JobRecord:
        """A new job of ``kind`` for ``request`` (validated, costed, stored and launched by its kind:
        ``submit("simulate", case)``, ``submit("identify", case, csv_text)``, ``submit("table2", seeds)``)."""
        return self.kind(kind).submit(*request)

    def rerun(self, job_id: str) -> JobRecord:
        job = self._require(job_id, params=True)
        if job.kind not in self.kinds:
            raise InputError("kind", f"a {job.kind!r} job cannot be rerun")
        return self.kinds[job.kind].rerun(job)

    def submitted(self, job: JobRecord) -> dict:
        """The parameters a job was submitted with, as its kind shows them (a job read with ``params``)."""
        kind = self.kinds.get(job.kind)
        return kind.submitted(job.params) if kind is not None else job.params.get("case", job.params)

    def out_dir(self, job_id: str, sub: str | None = None) -> str | None:
        """Where a worker writes a job's files: its directory (or ``sub`` in it); None for workers that
        do not share the service's disk (their files come back with the result)."""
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

    def launch(self, job: JobRecord, fn, *args) -> None:
        """Run ``fn(*args)`` on the runner as the work of ``job``: its progress and its end are recorded
        (what it returned stored by the job's kind)."""
        if self.runner.shares_disk:  # its writes are held to its share of the disk budget
            fn, args = tasks.within_allowance, (self.disk.allowance(job.id), str(self.job_dir(job.id)), fn, *args)
        future = self.runner.submit(fn, *args, on_progress=self._progress(job.id))
        self.track(job.id, future)
        future.add_done_callback(lambda f, job_id=job.id, kind=job.kind: self._on_done(job_id, kind, f))

    def track(self, job_id: str, work) -> None:
        """The future (or list of futures) a cancel of the job stops."""
        with self._lock:
            self._futures[job_id] = work

    def untrack(self, job_id: str) -> None:
        with self._lock:
            self._futures.pop(job_id, None)

    @staticmethod
    def outcome(future) -> tuple[object, BaseException | None]:
        try:
            if future.cancelled():
                return None, JobCancelled()
            exc = future.exception()
        except Exception as err:  # noqa: BLE001 - a Dask future of a lost worker, for one
            return None, err
        return (None, exc) if exc is not None else (future.result(), None)

    def _on_done(self, job_id: str, kind: str, future) -> None:
        self.untrack(job_id)
        allowance = self.disk.allowance(job_id)
        self.disk.release(job_id)
        value, exc = self.outcome(future)
        if exc is None:
            token = tasks.ALLOWANCE.set((allowance, str(self.job_dir(job_id))))  # (files stored here: Dask's)
            try:
                summary = self.kinds[kind].store_result(job_id, value)
            except (OSError, OutputOverBudget) as err:
                exc = err
            finally:
                tasks.ALLOWANCE.reset(token)
        if isinstance(exc, OutputOverBudget):
            self.disk.discard_outputs(job_id, keep=self.kinds[kind].kept_inputs)
        if exc is None:
            if not self.store.finish(job_id, "successful", "done", summary=summary):
                # Dismissed (or deleted) while the worker was writing: its files are not wanted.
                self._discard_results(job_id)
        elif isinstance(exc, JobCancelled):
            self.store.finish(job_id, "dismissed", "dismissed by the user")  # no-op if already dismissed
        else:
            log.info("job %s failed: %s", job_id, exc, exc_info=not isinstance(exc, (ValueError, WorkerDied)))
            self.store.finish(job_id, "failed", "failed", error=error_text(exc, self.redact))

    def _discard_results(self, job_id: str) -> None:
        status = self.store.status(job_id)
        if status is None:
            shutil.rmtree(self.job_dir(job_id), ignore_errors=True)
        elif status == "dismissed" or status == "failed" and self.closing:  # (failed by the shutdown)
            for suffix in ("json", "npz"):
                self.result_file(job_id, suffix).unlink(missing_ok=True)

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

        Raises :class:`ServiceUnavailable` once it has run on its worker for ``plot_time_s`` (its time
        budget: the worker is stopped, so that the next user's plot starts) or has waited and run for
        ``modal_timeout_s`` in all, and cancels the work when the client goes away (``is_disconnected``:
        an async callable).
        """
        key = self._cache_key(kind, request)
        cached = self._responses.get(key)
        if cached is not None:
            return cached
        attachments = self.attachments(request)
        began: list[float] = []  # when a worker started it (its first progress report)
        future = self.plot_runner.submit(fn, *args, self.cache_dir, attachments,
                                         on_progress=lambda _f: began.append(began[0] if began else time.monotonic()))
        loop = asyncio.get_running_loop()
        done = loop.create_future()
        future.add_done_callback(lambda f: loop.call_soon_threadsafe(lambda: done.done() or done.set_result(None)))
        deadline, budget_s = time.monotonic() + self.settings.modal_timeout_s, self.settings.plot_time_s
        try:
            while not done.done():
                await asyncio.wait([done], timeout=0.1)
                if began and not done.done() and time.monotonic() > began[0] + budget_s:
                    raise ServiceUnavailable(f"this plot ran for longer than its time budget of {budget_s:g} s "
                                             "(AXLELOAD_PLOT_TIME_S) and was stopped; use a coarser mesh or grid, or "
                                             "fewer modes")
                if time.monotonic() > deadline:
                    raise ServiceUnavailable(f"the computation took longer than {self.settings.modal_timeout_s:g} s "
                                             "(AXLELOAD_MODAL_TIMEOUT_S); use a coarser mesh or grid")
                if is_disconnected is not None and not done.done() and await is_disconnected():
                    raise asyncio.CancelledError()
        except BaseException:
            self.plot_runner.cancel(future)
            raise
        value, exc = self.outcome(future)
        if isinstance(exc, WorkerDied):
            raise ServiceUnavailable(str(exc))
        if isinstance(exc, (ArithmeticError, RuntimeError)) and not isinstance(exc, ServiceUnavailable):
            # The engine's numerics gave up on a bridge the schema's bounds let through (an eigen-solve
            # that did not converge, say): the bridge is the input to blame, not the service.
            raise InputError("bridge", f"the modes of this bridge could not be computed "
                             f"({self.redact(str(exc)) or 'a numerical failure'}); check its numbers") from None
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
            self.disk.release(job_id)  # (it writes no more; what it wrote is counted until it is deleted)
            return "dismissed", self.store.get(job_id)
        job = self._require(job_id)
        # The files first: on a full disk their space is what lets the store's own write succeed.
        shutil.rmtree(self.job_dir(job_id), ignore_errors=True)
        self.disk.release(job_id)
        self.store.delete(job_id)
        return "deleted", job

    # -- storage upkeep -------------------------------------------------------------------------
    def _maintenance_loop(self) -> None:
        # Renews this service's lease on its jobs every HEARTBEAT_S; the upkeep every maintenance_interval_s.
        due = time.monotonic() + self.settings.maintenance_interval_s
        while not self._stop.wait(min(HEARTBEAT_S, self.settings.maintenance_interval_s)):
            try:
                self.store.heartbeat()
                if time.monotonic() >= due:
                    due = time.monotonic() + self.settings.maintenance_interval_s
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
        if getattr(self, "runner", None) is not None:  # (not at start-up: done before the runner exists)
            self._fail_orphans()  # jobs of a service that went away since (another host's lease ran out)
            self.sweep_temporary(TEMP_AGE_S)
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


#: Longest file name a case may give (a name component; most file systems allow 255 bytes).
MAX_NAME_BYTES = 255


def confine_path(directory: Path, file: str, field: str, what: str, sub: str) -> Path:
    """``file`` resolved inside ``directory`` and naming a regular file there; else an :class:`InputError`
    at ``field`` (a name with a NUL byte or a control character, a name component over
    :data:`MAX_NAME_BYTES`, a path leaving the directory, no such file).

    An absolute path inside the directory is fine (a stored job holds one).
    """
    if any(ord(c) < 32 or ord(c) == 127 for c in file):
        raise InputError(field, "a file name must not contain a NUL byte or control characters")
    if any(len(part.encode("utf-8", "surrogatepass")) > MAX_NAME_BYTES for part in file.split("/")):
        raise InputError(field, f"a file name (each part of the path) must be at most {MAX_NAME_BYTES} bytes")
    root = directory.resolve()
    try:
        path = (root / file).resolve()
        inside = root in path.parents  # (an absolute path inside it, as a stored job has, is fine)
        exists = inside and path.is_file()
    except (OSError, ValueError, UnicodeError, RuntimeError):  # too long a path, a surrogate, a symlink loop ...
        raise InputError(field, f"not a usable file name in the {sub} directory (<data_dir>/{sub})") from None
    if not inside:
        raise InputError(field, f"must name a file inside the service's {sub} directory (<data_dir>/{sub}), "
                         "relative to it")
    if not exists:
        raise InputError(field, f"no {what} {path.relative_to(root)} in the {sub} directory")
    return path


def _touch(path: Path) -> None:
    """Mark a file as used now (its modification time), if it exists and may be touched."""
    try:
        os.utime(path)
    except OSError:  # missing (the worker says so) or read-only: nothing to refresh
        pass
