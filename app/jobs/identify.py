"""Identify axle loads from measured records: ``POST /api/identify``, job kind ``identify``.

The records (a measurements CSV, checked by the route) are kept in the job's directory, so the job
can be rerun. The result is a result document like a simulation's, with the reconstruction and
residual views. Its accelerometers are checked before it is queued, as a simulation's layout is
(:mod:`app.jobs.layout`).
"""
from __future__ import annotations

from .. import budget
from ..disk import check_written
from ..errors import InputError
from ..schemas import CaseSchema
from ..tasks import deliver, materialised, started, views_dir
from .base import JobKind, register
from .layout import check_submitted, warned


@register
class Identification(JobKind):
    name = "identify"
    result_formats = ("json", "csv", "npz")

    def submit(self, case: CaseSchema, csv_text: str):
        if case.identification is None:
            raise InputError("case.identification", "an 'identification' block is needed")
        if case.identification.inertia == "full":
            raise InputError("case.identification.inertia", "'full' needs the whole bridge's accelerations, which "
                             "measured data does not have; use 'sensors' or 'none'")
        service = self.service
        case = service.confined(case, "case.")
        budget.check_case(case, service.limits, prefix="case.")
        data = case.model_dump(mode="json")
        warnings = check_submitted(service, case, data, measured=True, prefix="case.")
        attachments = service.attachments(data)
        job = self.create({"case": data}, {"case": data}, budget.measured_output_bytes(case, csv_text, service.limits))
        job = warned(service, job, warnings)
        self.keep_measurements(job.id, csv_text)
        self.launch(job, run_identify_task, data, csv_text, service.out_dir(job.id), service.cache_dir, attachments)
        return job

    def rerun(self, job):
        return self.submit(CaseSchema.model_validate(job.params["case"]), self.measurements(job.id))


def run_identify_task(case_data: dict, csv_text: str, out_dir: str | None, cache_dir: str | bool,
                      attachments: dict[str, bytes] | None = None, progress=None) -> dict:
    """Identify axle loads from measured records; delivers the result like
    :func:`app.jobs.simulation.run_case_task` (it runs no time integration: no solver limits to pass); the
    views it writes to the job's directory are counted against the job's disk allowance as soon as they are
    written (:func:`app.disk.check_written`)."""
    import io

    from core import identify_case, read_records

    from ..dashboard import write_measured_views

    started(progress)
    with materialised(case_data, attachments) as data:
        case = CaseSchema.model_validate(data).to_core()
        records = read_records(io.StringIO(csv_text))
        result = identify_case(case, records, cache_dir=cache_dir)
        with views_dir(out_dir) as views:
            write_measured_views(case, records, result, views.path, cache_dir)  # reconstruction, residual
        check_written(out_dir, "its record views")
    return deliver(result, out_dir, "result", views.files)
