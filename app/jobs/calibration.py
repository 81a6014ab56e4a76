"""Calibrate a case's identification model with weighed trucks: ``POST /api/calibrations`` (the case's
vehicles simulated alone) and ``POST /api/calibrations/records`` (their measured crossing), job kind
``calibrate``.

The result is the calibrated model file (``result.json``), which ``POST /api/models/from-job/{id}``
saves where a case can name it; the summary holds the factors found.
"""
from __future__ import annotations

import json

from .. import budget
from ..errors import InputError
from ..schemas import CaseSchema
from ..tasks import hand_over, started
from .base import JobKind, register
from .layout import check_calibration, warned
from .simulation import bounded, check_rk4_steps


@register
class Calibration(JobKind):
    name = "calibrate"

    def submit(self, case: CaseSchema, csv_text: str | None = None):
        """A calibration job: the case's vehicles simulated alone, or ``csv_text``, their measured crossing."""
        if case.identification is None:
            raise InputError("identification", "calibration needs an 'identification' block")
        if case.identification.model is not None and case.identification.model.file is not None:
            raise InputError("identification.model.file", "calibrate a model specification, not a file")
        service = self.service
        case = service.confined(case) if csv_text is not None else service.check_case(case)
        data = case.model_dump(mode="json")
        # (the records' route takes the case as its form field "case")
        warnings = check_calibration(service, case, data, measured=csv_text is not None,
                                     prefix="" if csv_text is None else "case.")
        if csv_text is None:  # its vehicles simulated alone
            check_rk4_steps(case, service.limits)
        estimate = None if csv_text is None else budget.measured_output_bytes(case, csv_text, service.limits)
        job = self.create({"case": data, "measured": csv_text is not None}, data, estimate)
        job = warned(service, job, warnings)
        if csv_text is not None:
            self.keep_measurements(job.id, csv_text)
        self.launch(job, run_calibrate_task, data, service.out_dir(job.id), service.cache_dir, csv_text,
                    service.limits.as_dict())
        return job

    def rerun(self, job):
        return self.submit(CaseSchema.model_validate(job.params["case"]),
                           self.measurements(job.id) if job.params.get("measured") else None)


def run_calibrate_task(case_data: dict, out_dir: str | None, cache_dir: str | bool, csv_text: str | None = None,
                       limits: dict | None = None, progress=None) -> dict:
    """Calibrate a case's identification model with its vehicles (simulated alone, or their measured
    crossing ``csv_text``); the calibrated model file is the result (``result.json``); the summary
    holds the factors found. Its simulations are held to ``limits`` (:func:`~app.jobs.simulation.bounded`)."""
    import io

    from core import calibrate_case, read_records

    from ..schemas import calibrated_model_document

    started(progress)
    case = CaseSchema.model_validate(case_data)
    records = None if csv_text is None else read_records(io.StringIO(csv_text))
    calib = calibrate_case(bounded(case.to_core(), limits), records=records, cache_dir=cache_dir)
    files = {"result.json": json.dumps(calibrated_model_document(case, calib), allow_nan=False).encode()}
    summary = {"stiffness_factor": calib.stiffness_factor, "mass_factor": calib.mass_factor,
               "damping_ratio": calib.damping_ratio, "residual_percent": calib.residual_percent}
    return hand_over(summary, files, out_dir)
