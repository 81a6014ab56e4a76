"""Traffic over a weigh-in-motion installation: simulate a stream (``POST /api/streams``), weigh a
record (``POST /api/wim`` by a stream job's id, ``POST /api/wim/records`` with a file of your own),
and the files the dashboard draws. The work is in :mod:`app.jobs.stream` and :mod:`app.jobs.wim`."""
from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, File, Form, HTTPException, Path, Response, UploadFile
from fastapi.responses import FileResponse, JSONResponse

from ..api_models import CREATED, ERRORS, NOT_FOUND, Job
from ..deps import ServiceDep, SettingsDep
from ..schemas.stream_study import StreamStudyRequestSchema
from ..schemas.streams import StreamRequestSchema, WimOptionsSchema, WimRequestSchema
from ..schemas.wim import WimCaseSchema
from ..wim_views import vehicle_forces
from . import FieldLocRoute, form_json
from .jobs import _created, _job

router = APIRouter(prefix="/api", tags=["traffic"], route_class=FieldLocRoute, responses=ERRORS)


@router.post("/streams", response_model=Job, status_code=201, responses=CREATED, operation_id="submit_stream",
             summary="Simulate a traffic stream over an installation: record, truth and force histories")
def submit_stream(request: StreamRequestSchema, service: ServiceDep, response: Response) -> Job:
    return _created(service.submit("stream", request), response)


@router.post("/streams/study", response_model=Job, status_code=201, responses=CREATED, operation_id="submit_stream_study",
             summary="Accuracy on a traffic stream: simulate, weigh with and without detectors, score against the truth "
                     "(stream_accuracy.json as the result)")
def submit_stream_study(request: StreamStudyRequestSchema, service: ServiceDep, response: Response) -> Job:
    return _created(service.submit("stream_study", request), response)


@router.get("/streams/{job_id}/{what}", response_class=Response, responses=NOT_FOUND, operation_id="get_stream_file",
            summary="A stream job's record (CSV or HDF5), truth (JSON) or force histories (NPZ)")
def stream_file(job_id: str, what: Literal["record", "truth", "forces"], service: ServiceDep):
    job = _job(service, job_id)
    if job.kind != "stream" or job.status != "successful":
        raise HTTPException(404 if job.kind != "stream" else 409, f"job {job_id[:8]} is not a successful stream job")
    try:
        path, media_type = service.kind("stream").file(job_id, what)
    except (KeyError, ValueError):
        raise HTTPException(404, "the files of this job are missing; run it again") from None
    return FileResponse(path, media_type=media_type, filename=f"stream-{job_id[:8]}-{path.name}")


@router.post("/wim", response_model=Job, status_code=201, responses=CREATED, operation_id="submit_wim",
             summary="Weigh the traffic of a stream job's record: vehicle table, report and views")
def submit_wim(request: WimRequestSchema, service: ServiceDep, response: Response) -> Job:
    return _created(service.submit("wim", request), response)


@router.post("/wim/records", response_model=Job, status_code=201, responses=CREATED, operation_id="submit_wim_records",
             summary="Weigh the traffic of a record file (multipart: installation JSON text + measurements CSV or "
                     "HDF5 + options JSON text)")
def submit_wim_records(service: ServiceDep, settings: SettingsDep, response: Response,
                       case: str = Form(description="The installation case (JSON text; `GET /api/presets/wim`)"),
                       measurements: UploadFile = File(description="The record: measurements CSV with "
                                                       "'# hit,LANE,X_M,TIME_S' lines, or HDF5 "
                                                       "(docs/measurements-format.md)"),
                       options: str = Form("{}", description="WimOptions (JSON text): window, overlap, "
                                                             "model_uncertainty, limits")):
    installation = form_json(case, WimCaseSchema, "case")
    opts = form_json(options, WimOptionsSchema, "options")
    raw = measurements.file.read(settings.max_upload_bytes + 1)
    if len(raw) > settings.max_upload_bytes:
        raise HTTPException(413, f"measurements: larger than {settings.max_upload_bytes} bytes "
                                 "(AXLELOAD_MAX_UPLOAD_BYTES)")
    request = WimRequestSchema.model_construct(case=installation, stream="upload", options=opts)
    return _created(service.submit("wim", request, raw), response)


def _wim_file(service, job_id: str, name: str):
    job = _job(service, job_id)
    if job.kind != "wim":
        raise HTTPException(404, f"job {job_id[:8]} is not a wim job")
    if job.status != "successful":
        raise HTTPException(409, f"job {job_id[:8]} is {job.status}; its views are not available")
    path = service.job_dir(job_id) / name
    if not path.is_file():
        raise HTTPException(404, "the files of this job are missing; run it again")
    return path


@router.get("/wim/{job_id}/timeline", responses=NOT_FOUND, operation_id="get_wim_timeline",
            summary="The record's response channels as a min/max envelope (at most 1500 buckets), and the cars")
def wim_timeline(job_id: str, service: ServiceDep):
    return FileResponse(_wim_file(service, job_id, "timeline.json"), media_type="application/json")


@router.get("/wim/{job_id}/vehicles/{index}/forces", responses=NOT_FOUND, operation_id="get_wim_vehicle_forces",
            summary="A weighed truck's identified time-varying axle forces over its event (N; null off the span)")
def wim_vehicle_forces(job_id: str, service: ServiceDep, index: int = Path(ge=0, le=10_000_000)):
    try:
        return JSONResponse(vehicle_forces(_wim_file(service, job_id, "forces.npz"), index))
    except KeyError:
        raise HTTPException(404, f"wim job {job_id[:8]} has no vehicle {index}") from None
