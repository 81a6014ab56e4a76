"""Simulate a traffic stream over a weigh-in-motion installation: ``POST /api/streams``, job kind
``stream`` (the API's form of ``axleload stream simulate``).

The job's directory holds the record (``record.csv`` up to 600 s, ``record.h5`` beyond, as the CLI's
``--format auto``), ``truth.json`` (every vehicle: kind, lane, lateral position, speed, arrival,
spacings, static axle loads) and ``forces.npz`` (each axle's force while on the deck), served by
``GET /api/streams/{id}/{record|truth|forces}``. The result (``result.json``) is a summary: counts
of vehicles and clusters, the record's channels and clock, and those links. A ``wim`` job weighs
the record by the stream job's id (``POST /api/wim``).
"""
from __future__ import annotations

import json
from pathlib import Path

from .. import budget
from ..cli_stream import CSV_UP_TO_S
from ..disk import check_written
from ..errors import InputError
from ..schemas.streams import StreamRequestSchema
from ..tasks import Throttle, bridge_model, hand_over, materialised, started, views_dir
from .base import JobKind, register
from .simulation import bounded_solver

#: The files of a stream job a client may fetch, by the name of their link.
FILES = {"truth": "truth.json", "forces": "forces.npz"}


@register
class Stream(JobKind):
    name = "stream"

    def submit(self, request: StreamRequestSchema):
        service = self.service
        case = request.case
        case = case.model_copy(update={"bridge": service.confine_bridge(case.bridge, "case.bridge")})
        duration, seed = request.resolved()
        budget.check_bridge(case.bridge, service.limits, "case.bridge")
        field = "duration" if request.duration is not None else "case.traffic.duration"
        budget.check_stream(duration, case.sample_rate, len(case.stations), service.limits, field)
        fmt = request.format if request.format != "auto" else ("csv" if duration <= CSV_UP_TO_S else "h5")
        data = {"case": case.model_dump(mode="json"), "duration": duration, "seed": seed, "format": fmt}
        attachments = service.attachments(data["case"])
        job = self.create({"stream": data}, data)
        self.launch(job, run_stream_task, data, job.id, service.out_dir(job.id), service.cache_dir, attachments,
                    service.limits.as_dict())
        return job

    def rerun(self, job):
        return self.submit(StreamRequestSchema.model_validate(job.params["stream"]))

    def output_bytes(self, params: dict) -> int:
        """Its record (samples × channels), each vehicle's forces and truth (:func:`app.budget.stream_output_bytes`)."""
        data = params["stream"]
        return budget.stream_output_bytes(data["case"], float(data["duration"]), data["format"])

    def submitted(self, params: dict) -> dict:
        return params["stream"]

    def record_path(self, job_id: str, field: str = "stream") -> Path:
        """The record file of a successful stream job (``InputError`` naming ``field`` otherwise)."""
        job = self.service.get(job_id)
        if job is None or job.kind != self.name:
            raise InputError(field, f"no stream job {job_id[:64]}")
        if job.status != "successful":
            raise InputError(field, f"stream job {job_id[:8]} is {job.status}: its record can be weighed once it is "
                             "successful")
        try:
            name = json.loads(self.service.result_file(job_id).read_text(encoding="utf-8"))["record"]["file"]
        except (OSError, ValueError, KeyError):
            raise InputError(field, f"the files of stream job {job_id[:8]} are missing; run it again") from None
        path = self.service.job_dir(job_id) / Path(name).name
        if not path.is_file():
            raise InputError(field, f"the record of stream job {job_id[:8]} is missing; run it again")
        return path

    def file(self, job_id: str, what: str) -> tuple[Path, str]:
        """A stream job's file by its link name (``record``, ``truth``, ``forces``) and its media type;
        KeyError if there is none."""
        if what == "record":
            path = self.record_path(job_id)
            return path, "text/csv" if path.suffix == ".csv" else "application/x-hdf5"
        path = self.service.job_dir(job_id) / FILES[what]
        if not path.is_file():
            raise KeyError(what)
        return path, "application/json" if path.suffix == ".json" else "application/octet-stream"


def run_stream_task(data: dict, job_id: str, out_dir: str | None, cache_dir: str | bool,
                    attachments: dict[str, bytes] | None = None, limits: dict | None = None, progress=None) -> dict:
    """Simulate a stream (:func:`core.simulate_stream`): the record, ``truth.json``, ``forces.npz`` and
    the summary (``result.json``). Each of its simulated segments is held to ``limits``
    (:func:`~app.jobs.simulation.bounded_solver`); its files, written where the job's directory is, are counted
    against the job's disk allowance once written (:func:`app.disk.check_written`)."""
    from core import simulate_stream, write_forces, write_json_atomic, write_stream

    from ..schemas.wim import WimCaseSchema

    started(progress)
    duration, seed, fmt = data["duration"], data["seed"], data["format"]
    with materialised(data["case"], attachments) as case_data:
        case = WimCaseSchema.model_validate(case_data)
        installation = case.to_installation()
        model = bridge_model(case.bridge.to_core(), cache_dir)
        record, truth = simulate_stream(model, installation, case.traffic.to_core(seed=seed), duration,
                                        sample_rate_hz=case.sample_rate,
                                        settings=bounded_solver(case.solver.to_core(), limits),
                                        noise=case.noise.to_core(seed, case.kinematics), progress=Throttle(progress),
                                        temperature=case.temperature.to_core())
    name = f"record.{fmt}"
    doc = truth.to_dict()
    doc["record"] = name
    with views_dir(out_dir) as files:
        write_stream(record, Path(files.path) / name)
        check_written(out_dir, "its record")
        write_forces(truth, Path(files.path) / FILES["forces"])
        write_json_atomic(doc, Path(files.path) / FILES["truth"])
    check_written(out_dir, "its record, forces and truth")
    base = f"/api/streams/{job_id}"
    lanes = [{"lane": k, "trucks": sum(v["lane"] == k and v["kind"] == "truck" for v in doc["vehicles"]),
              "cars": sum(v["lane"] == k and v["kind"] == "car" for v in doc["vehicles"])}
             for k in range(len(installation.lanes))]
    summary = {"duration_s": float(duration), "seed": int(seed), "trucks": doc["trucks"], "cars": doc["cars"],
               "lanes": lanes, "clusters": doc["clusters"], "segments": doc["segments"]}
    result = {**summary, "schema": "axleload.stream_job/1",
              "record": {"file": name, "format": fmt, "channels": list(record.channels), "t0_s": record.t0_s,
                         "dt_s": record.dt_s, "n_samples": record.n_samples, "hits": int(record.hits.size)},
              "links": {"record": f"{base}/record", "truth": f"{base}/truth", "forces": f"{base}/forces",
                        "weigh": "/api/wim"}}
    return hand_over(summary, {**files.files, "result.json": json.dumps(result, allow_nan=False).encode()}, out_dir)
