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

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

from core import CaseError

from .. import budget
from ..errors import InputError
from ..schemas.streams import WimOptionsSchema, WimRequestSchema
from ..schemas.wim import WimCaseSchema
from ..tasks import Throttle, bridge_model, hand_over, materialised, started, views_dir
from .base import JobKind, register

_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"


@register
class Weighing(JobKind):
    name = "wim"
    result_formats = ("json", "csv", "md")
    result_files = {"json": ("vehicles.json", "application/json"), "csv": ("vehicles.csv", "text/csv"),
                    "md": ("report.md", "text/markdown")}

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
            job = self.create({"wim": data}, data)
        else:
            suffix = ".h5" if upload[:8] == _HDF5_MAGIC else ".csv"
            service.settings.jobs_dir.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=".upload-", suffix=suffix, dir=service.settings.jobs_dir)
            try:
                with os.fdopen(fd, "wb") as fh:
                    fh.write(upload)
                expected = check_record(tmp, installation, "measurements", len(upload))
                job = self.create({"wim": data}, data)
                path = service.job_dir(job.id) / f"record{suffix}"
                path.parent.mkdir(parents=True, exist_ok=True)
                os.replace(tmp, path)
            finally:
                if os.path.exists(tmp):
                    os.unlink(tmp)
        record = str(path) if service.runner.shares_disk else (path.suffix, path.read_bytes())
        self.launch(job, run_wim_task, data, record, expected, service.out_dir(job.id), service.cache_dir,
                    attachments)
        return job

    def rerun(self, job):
        data = job.params["wim"]
        request = WimRequestSchema.model_validate({**data, "stream": data["stream"] or "upload"})
        if data["stream"] is not None:
            return self.submit(request)
        kept = [p for p in (self.service.job_dir(job.id) / n for n in ("record.csv", "record.h5")) if p.is_file()]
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
def _record_file(record):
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
    from core import LegalLimits, weigh_file, write_wim_outputs

    from ..wim_views import forces_npz, timeline, timeline_bytes

    started(progress)
    opts = WimOptionsSchema.model_validate(data["options"])
    lim = opts.limits
    limits = LegalLimits(single_axle_n=lim.single_axle * 1e3, tandem_n=lim.tandem * 1e3, tridem_n=lim.tridem * 1e3,
                         gross_n=lim.gross * 1e3)
    throttle = Throttle(progress, span=0.85)
    with materialised(data["case"], attachments) as case_data, _record_file(record) as path:
        installation = WimCaseSchema.model_validate(case_data).to_installation()
        model = bridge_model(installation.bridge, cache_dir)
        result = weigh_file(path, installation, model, model_uncertainty=opts.model_uncertainty,
                            model_label="the case's bridge", window_s=opts.window, overlap_s=opts.overlap,
                            keep_forces=True,
                            progress=(lambda s: throttle(min(s / expected_s, 1.0))) if expected_s else None)
        forces = forces_npz(result["vehicles"])
        if progress is not None:
            progress(0.9)  # the timeline: one more pass over the record
        line = timeline(path, installation, result["record"]["duration_s"], result.get("car_list"))
    with views_dir(out_dir) as views:
        write_wim_outputs(result, views.path, limits)
    over = sum(1 for v in result["vehicles"] if v["gross_weight_n"] > limits.gross_n
               or any(a > limits.single_axle_n for a in v["axle_loads_n"]))
    summary = {"trucks": len(result["vehicles"]), "cars": result["cars"], "events": len(result["events"]),
               "multiple_presence": sum(1 for e in result["events"] if e["multiple_presence"]),
               "overloads": over, "duration_s": result["record"]["duration_s"], "stream": data["stream"]}
    files = {**views.files, "forces.npz": forces, "timeline.json": timeline_bytes(line)}
    return hand_over(summary, files, out_dir)
