"""A grid of cases run as one job: ``POST /api/sweeps``, job kind ``sweep``.

The grid is expanded (every case validated, confined and costed, on the plot worker when it sees the
service's files: :func:`expand_grid`) before the job is stored; the job
then waits for one of a few driver threads (one per worker, not one per sweep) that hands its cases to the
workers in chunks
(:mod:`app.jobs.sweep_run`). Its result is its table (``result.json``, schema
:data:`~app.jobs.sweep_run.SWEEP_SCHEMA`): written when the sweep starts (every row pending) and
rewritten as chunks finish, in whatever order they do; a stopped sweep keeps the rows it finished.
A case's full result is recomputed from the sweep's ``cases.json`` when it is first fetched
(:meth:`Sweep.case_result`, checked against its row), also while the sweep runs.
"""
from __future__ import annotations

import copy
import itertools
import json
import logging
import threading
from concurrent.futures import ThreadPoolExecutor, wait
from concurrent.futures import TimeoutError as FutureTimeout
from pathlib import Path

from pydantic import ValidationError

from core import presets
from core import write_json_atomic

from .. import budget, tasks
from ..budget import Limits
from ..errors import InputError, ServiceUnavailable, error_text
from ..runner import STOP_WAIT_S, JobCancelled, WorkerDied
from ..schemas import CaseSchema, SweepSchema, clean_loc
from .base import JobKind, register
from .layout import check_sweep, warned
from .simulation import run_case_task
from .sweep_run import SweepRun, SweepTable, close_sweep_table, same_numbers, sweep_chunks

log = logging.getLogger(__name__)

#: The cases a sweep ran (in its job directory): what a case's result is recomputed from.
SWEEP_CASES_SCHEMA = "axleload.sweep-cases/1"
SWEEP_CASES_FILE = "cases.json"
#: Most threads driving running sweeps at once (one per worker up to this).
MAX_DRIVERS = 16
#: Bytes of a sweep's table row, at most (its values, its summary, its link; the disk budget's estimate).
ROW_BYTES = 2_000
#: Deepest JSON value accepted in a sweep grid (a grid value replaces one case-file field).
MAX_GRID_DEPTH = 8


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


class CaseResultChanged(RuntimeError):
    """A sweep's case, recomputed on demand, no longer gives the numbers of the sweep's row: a 409."""


class CaseUnavailable(LookupError):
    """A sweep's case has no result to show (it failed, or was never run): a 404 saying why."""


class CasePending(CaseUnavailable):
    """A case of a running sweep that has not finished yet: a 409 (ask again once its row is done)."""


@register
class Sweep(JobKind):
    name = "sweep"
    partial_result = True

    def __init__(self, service):
        super().__init__(service)
        self._lock = threading.Lock()
        self._case_locks: dict[tuple[str, int], threading.Lock] = {}  # cases being recomputed
        self._drivers: ThreadPoolExecutor | None = None
        self._running: set = set()  # the drivers' futures, while unfinished (a shutdown waits for them)

    def submit(self, sweep: SweepSchema):
        service = self.service
        service.runner.prestart(tasks.preload)  # the workers start (and import) while the grid is expanded
        cases = self.expand(sweep)
        warnings = self.check_layouts(sweep, cases)
        data = sweep.model_dump(mode="json")
        job = self.create({"sweep": data, "n_cases": len(cases)}, data, self.sweep_output_bytes(sweep, cases))
        job = warned(service, job, warnings)
        future = self._driver().submit(self._run, job.id, sweep, cases)
        with self._lock:
            self._running.add(future)
        future.add_done_callback(self._forget)
        return job

    def _forget(self, future) -> None:
        with self._lock:
            self._running.discard(future)

    def check_layouts(self, sweep: SweepSchema, cases: list[dict]) -> list[str] | None:
        """The sensor layouts of a sweep's cases checked before it is queued (:func:`.layout.check_sweep`).

        A case whose layout cannot work is refused at its grid entry, naming its values (at ``base.<field>``
        when every case is refused for a field no grid entry changes), as any invalid case is: it would
        fail when it ran, and a sweep over accelerometer positions should say which position cannot work
        before anything runs. The warnings (a one-line layout, say) do not stop the sweep: they are the
        job's, each naming its cases.
        """
        warnings, refused = check_sweep(self.service, cases)
        if refused is None:
            return warnings
        indices, field, message = refused
        paths = list(sweep.grid)
        changed = any(p == field or p.startswith(field + ".") or field.startswith(p + ".") for p in paths)
        if len(indices) == len(cases) and not changed:
            raise InputError(f"base.{field}", message)
        label = ", ".join(f"{p}={_short(v)}" for p, v in cases[indices[0]]["values"].items())
        more = f" (and {len(indices) - 1} more case(s) with this layout)" if len(indices) > 1 else ""
        raise _grid_error(paths, f"case {indices[0]} ({label}){more} cannot run: {field}: {message}")

    def _driver(self) -> ThreadPoolExecutor:
        """The threads that hand sweeps' chunks to the workers: one per worker (at most
        :data:`MAX_DRIVERS`), not one per sweep; a sweep waits for one, ``accepted``, in submission order."""
        with self._lock:
            if self._drivers is None:
                n = max(1, min(MAX_DRIVERS, self.service.runner.workers))
                self._drivers = ThreadPoolExecutor(max_workers=n, thread_name_prefix="axleload-sweep")
            return self._drivers

    def close(self) -> None:
        """The driver threads end: the sweeps waiting for one are dropped (their jobs already failed by the
        shutdown), the running ones stop as their chunks did (waited for at most :data:`STOP_WAIT_S`)."""
        with self._lock:
            drivers, self._drivers = self._drivers, None
            running = list(self._running)
        if drivers is not None:
            drivers.shutdown(wait=False, cancel_futures=True)
            _done, left = wait([f for f in running if not f.cancelled()], timeout=STOP_WAIT_S)
            if left:
                log.warning("shutdown: %d sweep driver(s) still running after %.0f s", len(left), STOP_WAIT_S)

    def rerun(self, job):
        return self.submit(SweepSchema.model_validate(job.params["sweep"]))

    def sweep_output_bytes(self, sweep: SweepSchema, cases: list[dict]) -> int:
        """The bytes a sweep writes, at most: its table's rows, its ``cases.json`` and, when it keeps its
        cases' results (``case_results = "stored"``), each case's estimate. (A result recomputed on
        demand is written when it is fetched, and counted by the disk budget from then on.)"""
        total = sum(ROW_BYTES + len(json.dumps(c["case"], separators=(",", ":"))) for c in cases)
        if sweep.case_results == "stored":
            total += sum(budget.case_output_bytes(CaseSchema.model_validate(c["case"]), self.service.limits)
                         for c in cases)
        return total

    def submitted(self, params: dict) -> dict:
        return params["sweep"]

    def format_refusal(self, fmt: str) -> str:
        return "a sweep's result is a table (JSON); fetch each case's result for CSV or NPZ"

    def interrupted(self, job_id: str) -> None:
        # Its table keeps the rows it finished; the others were not run.
        close_sweep_table(self.service.result_file(job_id), "the service was shut down before this case finished"
                          if self.service.closing else "the service restarted before this case finished")

    def case_result_file(self, job_id: str, index: int, suffix: str = "json") -> Path:
        return self.service.job_dir(job_id) / "cases" / f"{index:05d}.{suffix}"

    def expand(self, sweep: SweepSchema) -> list[dict]:
        """Every case of a sweep's grid (a Cartesian product), validated, confined and costed.

        Errors name the grid entry (or the base when the base itself is at fault).
        """
        service = self.service
        paths = list(sweep.grid)
        values = [sweep.grid[p] for p in paths]
        n = 1
        for v in values:
            n *= len(v)
        seeds = sweep.seeds or [None]
        n *= len(seeds)
        if n > service.settings.max_sweep_cases:
            raise InputError("grid", f"{n} cases exceed the limit of {service.settings.max_sweep_cases} "
                                     "(AXLELOAD_MAX_SWEEP_CASES)")
        for path, vals in zip(paths, values):
            if any(_depth(v, MAX_GRID_DEPTH) > MAX_GRID_DEPTH for v in vals):
                raise InputError(f"grid.{path}", f"a value is nested deeper than {MAX_GRID_DEPTH} levels",
                                 loc=("grid", path))
        base = sweep.base.model_dump(mode="json")
        if not service.runner.shares_disk:  # (a cluster's workers cannot see the service's files to confine)
            return expand_grid(base, paths, values, seeds, service)
        # On the plot worker, not in the web process (1000 cases of 200 stations: seconds of CPU); this
        # request's thread only waits.
        future = service.plot_runner.submit(expand_grid_task, base, paths, values, seeds, str(service.modes_dir),
                                            str(service.models_dir), service.limits.as_dict())
        try:
            future.result(timeout=service.settings.modal_timeout_s)
        except FutureTimeout:
            service.plot_runner.cancel(future)
            raise ServiceUnavailable(f"checking the sweep's {n} cases took longer than "
                                     f"{service.settings.modal_timeout_s:g} s (AXLELOAD_MODAL_TIMEOUT_S)") from None
        except Exception:  # noqa: BLE001 - sorted out below
            pass
        cases, exc = service.outcome(future)
        if isinstance(exc, (WorkerDied, JobCancelled)):
            raise ServiceUnavailable(f"the sweep's cases could not be checked now ({exc}); submit it again")
        if exc is not None:
            raise exc
        return cases

    def _run(self, job_id: str, sweep: SweepSchema, cases: list[dict]) -> None:
        service = self.service
        store = service.store
        directory = service.job_dir(job_id)
        keep = sweep.case_results == "stored"
        futures: list = []
        table: SweepTable | None = None
        stopped: str | None = None  # why the sweep stopped before its end (its table is then closed)
        try:
            if store.status(job_id) != "accepted":
                return  # dismissed (or deleted) before it started
            # What each case ran, so that a case's full result can be recomputed when it is asked for.
            write_json_atomic({"schema": SWEEP_CASES_SCHEMA, "cases": [c["case"] for c in cases]},
                              directory / SWEEP_CASES_FILE)
            # The table, every row pending, before the sweep is marked running: a running sweep
            # always has its table to read (kept up to date as it goes on).
            table = SweepTable(service.result_file(job_id), list(sweep.grid) + (["seed"] if sweep.seeds else []),
                               cases)
            table.write()
            if not store.mark_running(job_id):
                stopped = "the sweep was dismissed before it started"
                return
            # Modes once per distinct bridge, into the shared disk cache, before the cases fan out
            # (on a worker: an eigen-solve does not belong in the web process).
            if service.runner.shares_disk:
                bridges = {json.dumps(c["case"]["bridge"], sort_keys=True): c["case"] for c in cases}
                warm = [service.runner.submit(tasks.warm_modes, case, service.cache_dir) for case in bridges.values()]
                service.track(job_id, warm)
                for fut in warm:
                    service.outcome(fut)  # a bridge that cannot be built fails its cases, each saying why
            if store.status(job_id) != "running":
                stopped = "the sweep was dismissed before this case finished"
                return
            attachments = {}
            for c in cases:
                attachments.update(service.attachments(c["case"]) or {})
            sweep_run = SweepRun(service, job_id, cases, attachments, keep, futures)
            chunks = sweep_chunks(len(cases), service.runner.workers)
            for chunk in chunks:
                sweep_run.submit(chunk, report=True)
            service.track(job_id, futures)  # (retries join this list: a cancel reaches them too)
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
                        table.put(i, {**row, "status": "failed", "error": error_text(exc, service.redact)})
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
            error = error_text(exc, service.redact)
            stopped = f"the sweep failed before this case finished: {error}"
            self._close_table(job_id, table, stopped)
            stopped = None
            store.finish(job_id, "failed", "failed", error=error)
        finally:
            for fut in list(futures):
                if not fut.done():
                    service.runner.cancel(fut)
            service.untrack(job_id)
            service.disk.release(job_id)
            if stopped is not None:
                self._close_table(job_id, table, stopped)

    def _close_table(self, job_id: str, table: SweepTable | None, reason: str) -> None:
        """A sweep that stops early keeps the rows it finished (unless the job is gone: deleted)."""
        if table is None or self.service.store.status(job_id) is None:
            return
        if self.service.closing:  # its worker was stopped by the service's shutdown, not by the user
            reason = "the service was shut down before this case finished"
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
        service = self.service
        path = self.case_result_file(job_id, index)
        if path.is_file():  # (kept: written by its worker once the case had finished)
            return path
        directory = service.job_dir(job_id)
        try:
            table = json.loads(service.result_file(job_id).read_text())
            row = table["rows"][index]
        except (OSError, ValueError, KeyError, IndexError, TypeError):
            raise KeyError(index) from None
        if index < 0:
            raise KeyError(index)
        status = row.get("status")
        if status == "pending":
            if service.store.status(job_id) in ("accepted", "running"):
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
                out_dir = service.out_dir(job_id, "cases")
                future = service.plot_runner.submit(run_case_task, case, out_dir, service.cache_dir, f"{index:05d}",
                                                    service.attachments(case), service.limits.as_dict())
                try:
                    future.result(timeout=service.settings.modal_timeout_s)
                except Exception:  # noqa: BLE001 - sorted out below
                    pass
                if not future.done():
                    service.plot_runner.cancel(future)
                    raise ServiceUnavailable(f"recomputing case {index} took longer than "
                                             f"{service.settings.modal_timeout_s:g} s (AXLELOAD_MODAL_TIMEOUT_S)")
                value, exc = service.outcome(future)
                if isinstance(exc, (WorkerDied, JobCancelled)):
                    raise ServiceUnavailable(f"case {index} could not be recomputed: {exc}")
                if exc is not None:
                    raise CaseResultChanged(f"case {index} now fails ({error_text(exc, service.redact)}); "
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


class _CaseChecker:
    """What :meth:`JobService.check_case` needs, on a worker: the service's directories and limits."""

    def __init__(self, modes_dir: Path, models_dir: Path, limits: Limits):
        self.modes_dir, self.models_dir, self.limits = modes_dir, models_dir, limits

    def confine_bridge(self, bridge, field: str = "bridge"):
        from ..service import JobService  # (the service imports the kinds of job)

        return JobService.confine_bridge(self, bridge, field)

    def confined(self, case: CaseSchema, prefix: str = "", touch: bool = True) -> CaseSchema:
        from ..service import JobService

        return JobService.confined(self, case, prefix, touch)

    def check_case(self, case: CaseSchema, prefix: str = "", touch: bool = True) -> CaseSchema:
        from ..service import JobService

        return JobService.check_case(self, case, prefix, touch)


def expand_grid_task(base: dict, paths: list[str], values: list[list], seeds: list, modes_dir: str, models_dir: str,
                     limits: dict, progress=None) -> list[dict]:
    """:func:`expand_grid` on a worker that sees the service's directories."""
    return expand_grid(base, paths, values, seeds, _CaseChecker(Path(modes_dir), Path(models_dir), Limits(**limits)))


def expand_grid(base: dict, paths: list[str], values: list[list], seeds: list, checker) -> list[dict]:
    """Every case of a sweep's grid (a Cartesian product of ``values`` at ``paths``, then ``seeds``),
    validated, confined and costed by ``checker`` (the service, or a :class:`_CaseChecker`); an
    :class:`InputError` names the grid entry (or the base when the base itself is at fault)."""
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
                model = checker.check_case(model)
            except InputError as exc:
                if exc.field == "bridge.file" and not any(p.startswith("bridge") for p in paths):
                    raise InputError("base.bridge.file", exc.message) from None
                raise _grid_error(paths, f"case ({label}) is invalid: {exc.field}: {exc.message}") from None
            cases.append({"values": dict(zip(paths, combo)) | ({"seed": seed} if seed is not None else {}),
                          "case": model.model_dump(mode="json")})
    return cases
