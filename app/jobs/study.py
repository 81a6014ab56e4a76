"""An accuracy study over simulated traffic: ``POST /api/studies``, job kind ``study`` (the API's form
of ``axleload study accuracy``).

The study runs on the service's workers in pieces (:mod:`app.jobs.chunks`): one task checks the
layout against the trucks and calibrates the model (:func:`core.studies.accuracy.prepare_study`),
then chunks of trucks run wherever the runner puts them (:func:`study_chunk_task`), each truck's row a
function of the setting, the calibration and its index alone, so the result is the serial run's.
The result is ``result.json`` (accuracy.json), with ``accuracy.csv`` and ``accuracy.md`` beside it.
While the study runs, ``result.json`` is the study of the trucks finished so far (``"complete":
false``, ``n_done``), rewritten at most every :data:`PARTIAL_WRITE_S`; a study that stops early keeps
it, saying why (``stopped``).
"""
from __future__ import annotations

import json
import logging
import threading
import time
from contextlib import contextmanager

from core import atomic_write, write_json_atomic

from .. import budget, tasks
from ..disk import check_output
from ..errors import InputError, OutputOverBudget, error_text
from ..runner import JobCancelled
from ..schemas import StudyRequestSchema
from ..tasks import started
from .base import JobKind, register
from .chunks import ChunkedRun, ChunkFailed, JobChunks, chunk_ranges

log = logging.getLogger(__name__)

#: Shortest interval between two writes of a running study's partial result (s).
PARTIAL_WRITE_S = 1.0
#: Most trucks in one task.
MAX_TRUCKS_PER_CHUNK = 25


@register
class Study(JobKind):
    name = "study"
    partial_result = True

    def submit(self, request: StudyRequestSchema):
        service = self.service
        if request.case is not None:
            request = request.model_copy(update={"case": service.check_case(request.case, "case.")})
        data = request.model_dump(mode="json")
        attachments = service.attachments(data["case"]) if data["case"] is not None else None
        check_layout(request)
        job = self.create({"study": data}, data)
        threading.Thread(target=self._run, args=(job.id, data, attachments), daemon=True,
                         name=f"study-{job.id[:8]}").start()
        return job

    def rerun(self, job):
        return self.submit(StudyRequestSchema.model_validate(job.params["study"]))

    def submitted(self, params: dict) -> dict:
        return params["study"]

    def output_bytes(self, params: dict) -> int:
        """Its rows, one per truck, and their tables."""
        return budget.OUTPUT_BASE_BYTES + budget.STUDY_TRUCK_BYTES * int(params["study"]["trucks"])

    def interrupted(self, job_id: str) -> None:
        # Its partial result keeps the trucks it finished, saying why the others are missing.
        path = self.service.result_file(job_id)
        try:
            doc = json.loads(path.read_text())
        except (OSError, ValueError):
            return
        if isinstance(doc, dict) and doc.get("complete") is False and not doc.get("stopped"):
            doc["stopped"] = ("the service was shut down before it finished" if self.service.closing
                              else "the service restarted before it finished")
            write_json_atomic(doc, path)

    def _run(self, job_id: str, data: dict, attachments: dict | None) -> None:
        service, store = self.service, self.service.store
        source = {"request": data, "attachments": attachments, "limits": service.limits.as_dict()}
        n, seed = data["trucks"], data["seed"]
        partial = work = None
        allowance = service.disk.allowance(job_id)  # what its directory may hold (the disk budget's estimate)
        try:
            if not store.mark_running(job_id):
                return  # dismissed (or deleted) before it started
            store.set_progress(job_id, 0.0, "checking the layout and calibrating the model")
            work = JobChunks(service, job_id, study_chunk_task, None, lambda f: f"{round(f * n)}/{n} trucks",
                             span=(0.05, 0.98))
            prepared = work.one(prepare_study_task, source, n, seed, service.cache_dir)
            with study_setting(source, local=True) as setting:
                partial = PartialStudy(service.result_file(job_id), setting, prepared, n, seed, allowance)
            work.args_of = lambda chunk: (source, prepared, n, seed, chunk, service.cache_dir)
            work.start(chunk_ranges(n, service.runner.workers, MAX_TRUCKS_PER_CHUNK))
            while work.outstanding:
                got = work.next(partial.wait_s())
                if got is None:
                    partial.write()
                    continue
                partial.add(got[1])
            study = partial.study()
            summary, files = study_outputs(study)
            check_output(service.job_dir(job_id), allowance, files, "its result")  # (replacing the partial one)
            tasks.store_files(files, service.job_dir(job_id))
            partial = None  # the final result is written
            store.finish(job_id, "successful", f"{n} trucks", summary=summary)
        except JobCancelled:
            self._stopped(job_id, partial, "the study was dismissed before it finished")
        except Exception as exc:  # the job fails, saying why
            cause = exc.cause if isinstance(exc, ChunkFailed) else exc
            if not isinstance(cause, ValueError):
                log.error("study %s failed", job_id, exc_info=cause)
            error = error_text(cause, service.redact)
            if isinstance(cause, OutputOverBudget):  # what it wrote goes, no partial result kept
                partial = None
                service.disk.discard_outputs(job_id)
            store.finish(job_id, "failed", "failed", error=error)
            self._stopped(job_id, partial, f"the study failed: {error}")
        finally:
            if work is not None:
                work.stop()
            service.untrack(job_id)

    def _stopped(self, job_id: str, partial: PartialStudy | None, reason: str) -> None:
        if partial is None or self.service.store.status(job_id) is None:
            return
        try:
            partial.write(reason if not self.service.closing else "the service was shut down before it finished")
        except (OSError, OutputOverBudget) as exc:
            log.warning("study %s: could not write its partial result: %s", job_id, exc)


def check_layout(request: StudyRequestSchema) -> None:
    """Refuse (a 422) a study whose stations cannot identify its trucks, before it is queued, when the
    bridge's span is known without its modes (else the study's first task refuses it)."""
    from core import CaseError, setting_from_case, study

    if request.case is None:
        return
    setting = setting_from_case(request.case.to_core())
    length = getattr(setting.bridge, "length_m", None)
    if length is None:
        return
    try:
        study.check_study(setting, request.trucks, request.seed, length_m=float(length))
    except CaseError as exc:
        raise InputError(f"case.{exc.field}", exc.message) from None


class PartialStudy:
    """The rows of a study's trucks as their chunks end, and ``result.json`` of those done so far."""

    def __init__(self, path, setting, prepared, n_trucks: int, seed: int, allowance: int | None = None):
        self.path, self.setting, self.prepared, self.n, self.seed = path, setting, prepared, n_trucks, seed
        self.allowance = allowance  # what the job's directory may hold (None: no disk budget)
        self.rows: dict[int, dict] = {}
        self._dirty, self._written = False, -1e9

    def add(self, rows: list[dict]) -> None:
        for row in rows:
            self.rows[row["truck"]["index"]] = row
        self._dirty = True

    def study(self) -> dict:
        from core import study

        return study.summarise_study(self.setting, self.prepared, self.n, self.seed, [self.rows[i] for i in sorted(self.rows)])

    def wait_s(self) -> float | None:
        if not self._dirty:
            return None
        return max(0.0, self._written + PARTIAL_WRITE_S - time.monotonic())

    def write(self, stopped: str | None = None) -> None:
        if not self.rows:
            return
        doc = {**self.study(), "complete": False, "n_done": len(self.rows)}
        if stopped:
            doc["stopped"] = stopped
        data = json.dumps(doc, allow_nan=False).encode()
        check_output(self.path.parent, self.allowance, {self.path.name: data}, "its partial result")
        atomic_write(self.path, lambda fh: fh.write(data))
        self._dirty, self._written = False, time.monotonic()


def study_outputs(study: dict) -> tuple[dict, dict[str, bytes]]:
    """A finished study's job summary and files (``result.json``, ``accuracy.csv``, ``accuracy.md``)."""
    from core import study_csv, study_markdown

    files = {"accuracy.csv": study_csv(study).encode(), "accuracy.md": study_markdown(study).encode(),
             "result.json": json.dumps(study, allow_nan=False).encode()}
    summary = {"cost323": {k: v.get("class") if isinstance(v, dict) else v for k, v in study["cost323"].items()},
               "moses_cost323": {k: v.get("class") if isinstance(v, dict) else v
                                 for k, v in study["moses"]["cost323"].items()},
               "dynamic_error_percent": study["dynamic_error_percent"],
               "dynamic_skill": {k: study["dynamic_skill"][k] for k in ("single_axle", "group_total")},
               "lateral": study["setting"]["lateral"]}
    return summary, files


@contextmanager
def study_setting(source, local: bool = False):
    """The study's :class:`~core.studies.accuracy.StudySetting`: ``source`` itself, or built from a request
    (``{"request": ..., "attachments": ..., "limits": ...}``: its case's modes file written where this process
    can read it, its simulations held to the service's limits (:func:`~app.jobs.simulation.bounded_solver`);
    ``local``: the service's own paths, for what does not read the bridge)."""
    from dataclasses import replace

    from core import baseline_setting, setting_from_case

    from .simulation import bounded_solver

    if not isinstance(source, dict):
        yield source
        return
    data, attachments = source["request"], None if local else source["attachments"]
    limits = source.get("limits")
    if data["case"] is None:
        setting = baseline_setting()
        yield replace(setting, solver=bounded_solver(setting.solver, limits))
        return
    with tasks.materialised(data["case"], attachments) as case_data:
        request = StudyRequestSchema.model_validate({**data, "case": case_data})
        setting = setting_from_case(request.case.to_core())
        yield replace(setting, solver=bounded_solver(setting.solver, limits))


def prepare_study_task(source, n_trucks: int, seed: int, cache_dir: str | bool | None, progress=None):
    """Check the layout against the study's trucks and calibrate its model (a picklable preparation)."""
    from core import study

    started(progress)
    with study_setting(source) as setting:
        study.check_study(setting, n_trucks, seed, cache_dir)
        return study.prepare_study(setting, seed, cache_dir)


def study_chunk_task(source, prepared, n_trucks: int, seed: int, indices: range, cache_dir: str | bool | None,
                     progress=None) -> list[dict]:
    """The rows of trucks ``indices`` of a study (:func:`core.studies.accuracy.study_rows`)."""
    from core import study

    started(progress)
    with study_setting(source) as setting:
        return study.study_rows(setting, prepared, n_trucks, seed, indices, cache_dir=cache_dir, progress=progress)


def run_study_chunked(runner, setting, n_trucks: int, seed: int, cache_dir=None, progress=None,
                      timings: dict | None = None) -> dict:
    """A whole study on ``runner`` (the CLI's ``--workers`` / ``--dask``): the preparation on one worker
    (the others start meanwhile), then chunks of trucks; the same result as :func:`core.run_study`.
    ``timings`` (a dict, optional) receives the wall times of the two parts (``prepare_s``, ``trucks_s``)."""
    from core import study

    started_at = time.perf_counter()
    runner.prestart(tasks.preload)
    prepared = runner.submit(prepare_study_task, setting, n_trucks, seed, cache_dir).result()
    prepared_at = time.perf_counter()
    rows: dict[int, dict] = {}
    run = ChunkedRun(runner, study_chunk_task, lambda chunk: (setting, prepared, n_trucks, seed, chunk, cache_dir),
                     (lambda f: progress(f) is not False) if progress is not None else None)
    run.start(chunk_ranges(n_trucks, runner.workers, MAX_TRUCKS_PER_CHUNK))
    try:
        while run.outstanding:
            _chunk, value = run.next()
            rows.update((r["truck"]["index"], r) for r in value)
    except ChunkFailed as exc:
        raise exc.cause from None
    finally:
        run.stop()
    if timings is not None:
        timings.update(prepare_s=prepared_at - started_at, trucks_s=time.perf_counter() - prepared_at)
    return study.summarise_study(setting, prepared, n_trucks, seed, [rows[i] for i in sorted(rows)])
