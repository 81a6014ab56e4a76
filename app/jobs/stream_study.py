"""Accuracy on a traffic stream: ``POST /api/streams/study``, job kind ``stream_study`` (the API's
form of ``axleload study stream``).

The result (``result.json``) is ``stream_accuracy.json``: detection, axle count, speed, lane and
lateral errors, the COST 323 classes with and without detectors, multiple presence, the intervals'
coverage, and truck by truck what was found; ``stream_accuracy.md`` beside it (``?format=md``).
"""
from __future__ import annotations

import json

from .. import budget
from ..schemas.stream_study import StreamStudyRequestSchema
from ..tasks import Throttle, hand_over, materialised, started
from .base import JobKind, register
from .simulation import bounded_solver


@register
class StreamStudy(JobKind):
    name = "stream_study"
    result_formats = ("json", "md")
    result_files = {"md": ("stream_accuracy.md", "text/markdown")}

    def format_refusal(self, fmt: str) -> str:
        return "a stream study's result is json (stream_accuracy.json) or md (stream_accuracy.md)"

    def submit(self, request: StreamStudyRequestSchema):
        from core import presets

        from ..schemas.wim import WimCaseSchema

        service = self.service
        case = request.case if request.case is not None else WimCaseSchema.model_validate(presets.preset("wim"))
        case = case.model_copy(update={"bridge": service.confine_bridge(case.bridge, "case.bridge")})
        budget.check_bridge(case.bridge, service.limits, "case.bridge")
        budget.check_stream(request.duration, case.sample_rate, len(case.stations), service.limits, "duration")
        budget.check_stream_study(request.duration, case.sample_rate, service.limits, "duration")
        data = {**request.model_dump(mode="json"), "case": case.model_dump(mode="json")}
        attachments = service.attachments(data["case"])
        job = self.create({"stream_study": data}, data)
        self.launch(job, run_stream_study_task, data, service.out_dir(job.id), attachments, service.limits.as_dict())
        return job

    def rerun(self, job):
        return self.submit(StreamStudyRequestSchema.model_validate(job.params["stream_study"]))

    def output_bytes(self, params: dict) -> int:
        """Its report, a few rows per vehicle of the stream (the record itself is not kept)."""
        data = params["stream_study"]
        return budget.OUTPUT_BASE_BYTES + int(budget.STUDY_TRUCK_BYTES / 2 * budget.stream_vehicles(
            data["case"], float(data["duration"])))

    def submitted(self, params: dict) -> dict:
        return params["stream_study"]


def run_stream_study_task(data: dict, out_dir: str | None, attachments: dict[str, bytes] | None = None,
                          limits: dict | None = None, progress=None) -> dict:
    """Simulate, weigh and score a stream (:func:`core.run_stream_study`): ``result.json``
    (stream_accuracy.json) and ``stream_accuracy.md``; its simulations (the stream's segments, the calibration
    crossings) held to ``limits`` (:func:`~app.jobs.simulation.bounded_solver`)."""
    from core import (
        IDEALISED_STREAM,
        SolverSettings,
        StreamSetting,
        run_stream_study,
        stream_markdown,
    )

    from ..schemas.wim import WimCaseSchema

    started(progress)
    with materialised(data["case"], attachments) as case_data:
        case = WimCaseSchema.model_validate(case_data)
        installation = case.to_installation()
        seed, duration = int(data["seed"]), float(data["duration"])
        kinds = ("detectors", "records") if installation.kinematics == "detectors" else ("records",)
        setting = StreamSetting() if data["setting"] == "realistic" else IDEALISED_STREAM
        study = run_stream_study(installation, case.traffic.to_core(seed=seed), duration, seed=seed,
                                 noise=case.noise.to_core(seed, case.kinematics), setting=setting, kinematics=kinds,
                                 progress=Throttle(progress), temperature=case.temperature.to_core(),
                                 solver=bounded_solver(SolverSettings(), limits))
    files = {"result.json": json.dumps(study, allow_nan=False).encode(),
             "stream_accuracy.md": stream_markdown(study).encode()}
    summary = {kin: {"trucks": study[kin]["trucks"], "detected": study[kin]["detected"],
                     "false_detections": study[kin]["false_detections"],
                     "axle_count_correct": study[kin]["axle_count_correct"],
                     "gross_vehicle_weight": study[kin]["cost323"]["gross_vehicle_weight"].get("class")}
               for kin in kinds}
    return hand_over(summary, files, out_dir)
