"""An accuracy study over simulated traffic: ``POST /api/studies``, job kind ``study`` (the API's form
of ``axleload study accuracy``).

The result is ``result.json`` (accuracy.json), with ``accuracy.csv`` and ``accuracy.md`` beside it.
"""
from __future__ import annotations

import json

from ..schemas import StudyRequestSchema
from ..tasks import Throttle, hand_over, started
from .base import JobKind, register


@register
class Study(JobKind):
    name = "study"

    def submit(self, request: StudyRequestSchema):
        service = self.service
        if request.case is not None:
            request = request.model_copy(update={"case": service.check_case(request.case, "case.")})
        data = request.model_dump(mode="json")
        job = self.create({"study": data}, data)
        self.launch(job, run_study_task, data, service.out_dir(job.id), service.cache_dir)
        return job

    def rerun(self, job):
        return self.submit(StudyRequestSchema.model_validate(job.params["study"]))

    def submitted(self, params: dict) -> dict:
        return params["study"]


def run_study_task(request_data: dict, out_dir: str | None, cache_dir: str | bool, progress=None) -> dict:
    """An accuracy study: ``result.json`` (accuracy.json), ``accuracy.csv`` and ``accuracy.md``."""
    from core import study_csv, study_markdown

    from ..study import run_accuracy_study

    started(progress)
    req = StudyRequestSchema.model_validate(request_data)
    study = run_accuracy_study(req.case, req.trucks, req.seed, progress=Throttle(progress), cache_dir=cache_dir)
    files = {"accuracy.csv": study_csv(study).encode(), "accuracy.md": study_markdown(study).encode(),
             "result.json": json.dumps(study, allow_nan=False).encode()}
    summary = {"cost323": {k: v.get("class") if isinstance(v, dict) else v for k, v in study["cost323"].items()},
               "moses_cost323": {k: v.get("class") if isinstance(v, dict) else v
                                 for k, v in study["moses"]["cost323"].items()},
               "dynamic_error_percent": study["dynamic_error_percent"],
               "dynamic_skill": {k: study["dynamic_skill"][k] for k in ("single_axle", "group_total")},
               "lateral": study["setting"]["lateral"]}
    return hand_over(summary, files, out_dir)
