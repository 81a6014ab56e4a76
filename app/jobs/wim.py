"""Weigh the traffic of a continuous record: ``POST /api/wim`` (the record of a finished ``stream``
job, by its id) and ``POST /api/wim/records`` (a record of your own: measurements CSV or HDF5), job
kind ``wim`` (the API's form of ``axleload wim``).

The record is checked before the job is queued (a 422 naming the field): its header, its channels
against the installation's stations (and those the weighing needs), every detector hit (time order,
lanes the installation has) and the first block of samples. A bad value further on (NaN, a gap in
the time column) fails the job, naming the row. An uploaded record is kept in the job's directory
(``record.csv`` or ``record.h5``: the job can be rerun); a stream's is read where it is.

The result: ``vehicles.json`` (``?format=json``, schema ``axleload.wim/1``), ``vehicles.csv``
(``csv``) and ``report.md`` (``md``); for the dashboard ``timeline.json`` and ``forces.npz``
(:mod:`app.wim_views`).
"""
from __future__ import annotations

import logging
import os
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path

from core import CaseError

from .. import budget
from ..disk import check_written
from ..errors import InputError, OutputOverBudget, error_text
from ..runner import JobCancelled
from ..schemas.streams import WimOptionsSchema, WimRequestSchema
from ..schemas.wim import WimCaseSchema
from ..tasks import Throttle, bridge_model, hand_over, materialised, started, views_dir
from .base import DEFAULT_OUTPUT_BYTES, JobKind, register
from .chunks import ChunkFailed, JobChunks
from .wim_chunks import args_of_ranges, check_ranges, wim_windows_task, window_chunks

log = logging.getLogger(__name__)
_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
#: An uploaded record as the job's directory keeps it (for a rerun).
RECORD_FILES = ("record.csv", "record.h5")


@register
class Weighing(JobKind):
    name = "wim"
    result_formats = ("json", "csv", "md")
    result_files = {"json": ("vehicles.json", "application/json"), "csv": ("vehicles.csv", "text/csv"),
                    "md": ("report.md", "text/markdown")}
    kept_inputs = RECORD_FILES  # (an uploaded record)

    def format_refusal(self, fmt: str) -> str:
        return "a wim job's result is json (vehicles.json), csv (vehicles.csv) or md (report.md)"

    def submit(self, request: WimRequestSchema, upload: bytes | None = None):
        """A weighing of ``request.stream``'s record, or (``upload``) of a record file's bytes, the
        request's ``stream`` then being ignored."""
        service = self.service
        case = request.case.model_copy(update={"bridge": service.confine_bridge(request.case.bridge, "case.bridge")})
        budget.check_bridge(case.bridge, service.limits, "case.bridge")
        installation = case.to_installation()
        data = {"case": case.model_dump(mode="json"), "options": request.options.model_dump(mode="json"),
                "stream": None if upload is not None else request.stream}
        attachments = service.attachments(data["case"])
        if upload is None:
            path = service.kind("stream").record_path(request.stream)
            expected = check_record(path, installation, "stream")
            job = self.create({"wim": data}, data, self.record_bytes(case, expected))
        else:
            suffix = ".h5" if upload[:8] == _HDF5_MAGIC else ".csv"
            service.settings.jobs_dir.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=".upload-", suffix=suffix, dir=service.settings.jobs_dir)
            try:
                with os.fdopen(fd, "wb") as fh:
                    fh.write(upload)
                expected = check_record(tmp, installation, "measurements", len(upload))
                job = self.create({"wim": data}, data, self.record_bytes(case, expected, len(upload)))
                path = service.job_dir(job.id) / f"record{suffix}"
                path.parent.mkdir(parents=True, exist_ok=True)
                os.replace(tmp, path)
            finally:
                if os.path.exists(tmp):
                    os.unlink(tmp)
        record = str(path) if service.runner.shares_disk else (path.suffix, path.read_bytes())
        chunks = window_chunks(expected, request.options.window, request.options.overlap, service.runner.workers)
        if service.runner.workers > 1 and len(chunks) > 1:  # windows over the workers
            threading.Thread(target=self._run_windows, args=(job.id, data, record, chunks, attachments), daemon=True,
                             name=f"wim-{job.id[:8]}").start()
        else:
            self.launch(job, run_wim_task, data, record, expected, service.out_dir(job.id), service.cache_dir,
                        attachments)
        return job

    @staticmethod
    def record_bytes(case, duration_s: float | None, upload: int = 0) -> int:
        """Its files from the record's length (:func:`app.budget.record_output_bytes`), and the uploaded record."""
        estimate = budget.record_output_bytes(duration_s, case.sample_rate, len(case.stations))
        return upload + (estimate if estimate is not None else DEFAULT_OUTPUT_BYTES)

    def _run_windows(self, job_id: str, data: dict, record, chunks: list[range], attachments) -> None:
        """The weighing in ranges of windows on the workers (:mod:`app.jobs.wim_chunks`), then the timeline
        on one; the outputs are those of :func:`run_wim_task`."""
        from core import merge_windows

        from .. import tasks

        service, store = self.service, self.service.store
        work = None
        # Its writes in this thread held to its share of the disk budget, as a job's on a worker.
        token = tasks.ALLOWANCE.set((service.disk.allowance(job_id), str(service.job_dir(job_id))))
        try:
            if not store.mark_running(job_id):
                return
            work = JobChunks(service, job_id, wim_windows_task,
                             args_of_ranges(chunks, data, record, service.cache_dir, attachments, True),
                             lambda f: f"{100 * f:.0f} % of the record weighed", span=(0.0, 0.85))
            work.start(chunks)
            pieces = []
            while work.outstanding:
                pieces.append(work.next())
            installation = WimCaseSchema.model_validate(data["case"]).to_installation()
            result = merge_windows(check_ranges(pieces), installation, "the case's bridge")
            store.set_progress(job_id, 90.0, "the timeline")
            line = work.one(wim_timeline_task, data, record, result["record"]["duration_s"], attachments)
            line["cars"] = result.get("car_list") or []
            summary = self.store_result(job_id, wim_outputs(data, result, line, service.out_dir(job_id)))
            store.finish(job_id, "successful", "done", summary=summary)
        except JobCancelled:
            pass  # dismissed: its status says so
        except Exception as exc:  # the job fails, saying why
            cause = exc.cause if isinstance(exc, ChunkFailed) else exc
            if not isinstance(cause, ValueError):
                log.error("weighing %s failed", job_id, exc_info=cause)
            if isinstance(cause, OutputOverBudget):  # what it wrote goes; an uploaded record stays (a rerun)
                service.disk.discard_outputs(job_id, keep=self.kept_inputs)
            store.finish(job_id, "failed", "failed", error=error_text(cause, service.redact))
        finally:
            tasks.ALLOWANCE.reset(token)
            if work is not None:
                work.stop()
            service.untrack(job_id)

    def rerun(self, job):
        data = job.params["wim"]
        request = WimRequestSchema.model_validate({**data, "stream": data["stream"] or "upload"})
        if data["stream"] is not None:
            return self.submit(request)
        kept = [p for p in (self.service.job_dir(job.id) / n for n in RECORD_FILES) if p.is_file()]
        if not kept:
            raise InputError("measurements", f"the record job {job.id[:8]} was submitted with is missing")
        return self.submit(request, kept[0].read_bytes())

    def submitted(self, params: dict) -> dict:
        return params["wim"]


def _refused(field: str, where: str, exc: CaseError) -> InputError:
    sub = exc.field.removeprefix("measurements").lstrip(".")
    text = f"{sub}: {exc.message}" if sub else exc.message
    return InputError(field, f"{where}{text}")


def check_record(path, installation, field: str, size: int | None = None) -> float | None:
    """Refuse a record that cannot be weighed through ``installation`` (the module docstring's checks),
    naming ``field``; returns its length (s) as far as it is known without reading it all."""
    from core import iter_windows

    where = "the stream's record: " if field == "stream" else ""
    windows = iter_windows(path, 1.0, 0.0, installation)
    try:
        first = next(windows, None)
    except CaseError as exc:
        raise _refused(field, where, exc) from None
    finally:
        windows.close()
    if first is None:
        raise InputError(field, f"{where}the record holds no samples")
    needed = [f"{n}.{installation.response}" for n in (*installation.weigh_stations, *installation.axle_stations)]
    needed += [f"{n}.acceleration" for n in installation.accelerometers]
    missing = [c for c in dict.fromkeys(needed) if c not in first.channels]
    if missing:
        raise InputError(field, f"{where}the record has no channel {', '.join(missing)}; the installation weighs with "
                         f"it (the record has {', '.join(sorted(first.channels))})")
    size = Path(path).stat().st_size if size is None else size
    if str(path).endswith(".h5"):
        return size / (8.0 * max(len(first.channels), 1)) * first.dt_s
    return size / max(1.0, 21.0 * (len(first.channels) + 1)) * first.dt_s  # CSV: ~21 characters a value


@contextmanager
def record_file(record):
    """The record as a file path: as it is, or written from ``(suffix, bytes)`` to a private temporary file."""
    if isinstance(record, str):
        yield record
        return
    suffix, data = record
    with tempfile.TemporaryDirectory(prefix="axleload-record-") as tmp:
        path = Path(tmp) / f"record{suffix}"
        path.write_bytes(data)
        yield str(path)


def run_wim_task(data: dict, record, expected_s: float | None, out_dir: str | None, cache_dir: str | bool,
                 attachments: dict[str, bytes] | None = None, progress=None) -> dict:
    """Weigh a record (:func:`core.weigh_file`): ``vehicles.json``, ``vehicles.csv``, ``report.md``,
    ``timeline.json`` and ``forces.npz``; the summary counts trucks, cars, events and overloads."""
    from core import weigh_file

    from ..wim_views import timeline

    started(progress)
    opts = WimOptionsSchema.model_validate(data["options"])
    throttle = Throttle(progress, span=0.85)
    with materialised(data["case"], attachments) as case_data, record_file(record) as path:
        installation = WimCaseSchema.model_validate(case_data).to_installation()
        model = bridge_model(installation.bridge, cache_dir)
        result = weigh_file(path, installation, model, model_uncertainty=opts.model_uncertainty,
                            model_label="the case's bridge", window_s=opts.window, overlap_s=opts.overlap,
                            keep_forces=True,
                            progress=(lambda s: throttle(min(s / expected_s, 1.0))) if expected_s else None)
        if progress is not None:
            progress(0.9)  # the timeline: one more pass over the record
        line = timeline(path, installation, result["record"]["duration_s"], result.get("car_list"))
    return wim_outputs(data, result, line, out_dir)


def wim_timeline_task(data: dict, record, duration_s: float, attachments: dict[str, bytes] | None = None,
                      progress=None) -> dict:
    """The dashboard's timeline of a record (:func:`app.wim_views.timeline`; its cars are added by the caller)."""
    from ..wim_views import timeline

    started(progress)
    with materialised(data["case"], attachments) as case_data, record_file(record) as path:
        return timeline(path, WimCaseSchema.model_validate(case_data).to_installation(), duration_s)


def wim_outputs(data: dict, result: dict, line: dict, out_dir: str | None) -> dict:
    """A weighing's files (vehicles.json, .csv, report.md, forces.npz, timeline.json) and summary, handed over."""
    from core import LegalLimits, write_wim_outputs

    from ..wim_views import forces_npz, timeline_bytes

    lim = WimOptionsSchema.model_validate(data["options"]).limits
    limits = LegalLimits(single_axle_n=lim.single_axle * 1e3, tandem_n=lim.tandem * 1e3, tridem_n=lim.tridem * 1e3,
                         gross_n=lim.gross * 1e3)
    forces = forces_npz(result["vehicles"])
    with views_dir(out_dir) as views:
        write_wim_outputs(result, views.path, limits)
    check_written(out_dir, "its vehicle table and report")
    over = sum(1 for v in result["vehicles"] if v["gross_weight_n"] > limits.gross_n
               or any(a > limits.single_axle_n for a in v["axle_loads_n"]))
    summary = {"trucks": len(result["vehicles"]), "cars": result["cars"], "events": len(result["events"]),
               "multiple_presence": sum(1 for e in result["events"] if e["multiple_presence"]),
               "overloads": over, "duration_s": result["record"]["duration_s"], "stream": data["stream"]}
    files = {**views.files, "forces.npz": forces, "timeline.json": timeline_bytes(line)}
    return hand_over(summary, files, out_dir)
