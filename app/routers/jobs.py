"""Jobs: submit a case, watch it, fetch its result (JSON, CSV, NPZ), cancel or delete it; sweeps."""
from __future__ import annotations

import os
from typing import Literal

from fastapi import APIRouter, HTTPException, Query, Response, status
from fastapi.responses import FileResponse, StreamingResponse

from ..api_models import CASE_RESULT, CONFLICT, CREATED, ERRORS, NOT_FOUND, Job, JobPage
from ..deps import ServiceDep
from ..errors import FilesMissing
from core import csv_rows, read_npz
from ..schemas import CaseSchema, StudyRequestSchema, SweepSchema
from ..jobs.sweep import CasePending, CaseResultChanged, CaseUnavailable
from ..store import STATUSES
from . import FieldLocRoute

router = APIRouter(prefix="/api", tags=["jobs"], route_class=FieldLocRoute, responses=ERRORS)

#: Largest offset of a listing (beyond any real store; keeps the number inside SQL's integers).
MAX_OFFSET = 1_000_000_000
JOB_ID = {"min_length": 1, "max_length": 64}
#: CSV bytes per byte of a result's NPZ, about (a float64 as text and its separator, 8 bytes in the NPZ):
#: a CSV likely over AXLELOAD_GZIP_MAX_BYTES is sent uncompressed (``no-transform``).
CSV_PER_NPZ_BYTE = 3

RESULT_RESPONSES = {
    200: {"description": "JSON (the result, or a sweep's table), CSV (one row per step, units in the header) "
                         "or NPZ (the arrays)",
          "content": {"application/json": {"schema": {"type": "object"}},
                      "text/csv": {"schema": {"type": "string"}},
                      "text/markdown": {"schema": {"type": "string"}},
                      "application/octet-stream": {"schema": {"type": "string", "format": "binary"}}}},
    **NOT_FOUND, **CONFLICT,
}


def _created(job, response: Response) -> Job:
    response.status_code = status.HTTP_201_CREATED
    response.headers["Location"] = f"/api/jobs/{job.id}"
    return Job.of(job)


@router.post("/jobs", response_model=Job, status_code=201, summary="Simulate (and identify) one case",
             operation_id="submit_job", responses=CREATED)
def submit_job(case: CaseSchema, service: ServiceDep, response: Response) -> Job:
    return _created(service.submit("simulate", case), response)


@router.post("/sweeps", response_model=Job, status_code=201, summary="Run a grid of cases as one job",
             operation_id="submit_sweep", responses=CREATED)
def submit_sweep(sweep: SweepSchema, service: ServiceDep, response: Response) -> Job:
    return _created(service.submit("sweep", sweep), response)


@router.post("/calibrations", response_model=Job, status_code=201,
             summary="Calibrate the identification model with the case's vehicles as weighed trucks",
             operation_id="submit_calibration", responses=CREATED)
def submit_calibration(case: CaseSchema, service: ServiceDep, response: Response) -> Job:
    return _created(service.submit("calibrate", case), response)


@router.post("/studies", response_model=Job, status_code=201,
             summary="COST 323 accuracy study over simulated traffic (accuracy.json as the result)",
             operation_id="submit_study", responses=CREATED)
def submit_study(request: StudyRequestSchema, service: ServiceDep, response: Response) -> Job:
    return _created(service.submit("study", request), response)


@router.get("/jobs", response_model=JobPage, operation_id="list_jobs")
def list_jobs(service: ServiceDep, offset: int = Query(0, ge=0, le=MAX_OFFSET), limit: int = Query(50, ge=1, le=1000),
              status_: Literal[STATUSES] | None = Query(None, alias="status")) -> JobPage:
    items, total = service.list(offset=offset, limit=limit, status=status_)
    return JobPage(items=[Job.of(j) for j in items], total=total, offset=offset,
                   limit=min(limit, service.settings.page_size_limit))


def _job(service, job_id: str, params: bool = False):
    job = service.get(job_id, params=params)
    if job is None:
        raise HTTPException(404, f"no job {job_id[:64]}")
    return job


def _format_error(message: str) -> HTTPException:
    return HTTPException(422, [{"loc": ["query", "format"], "msg": message, "type": "value_error"}])


def _result_response(path_json, path_npz, fmt: str, filename: str, gzip_max_bytes: int):
    needed = path_json if fmt == "json" else path_npz
    if not needed.is_file():
        # Removed from disk behind the service's back (or by retention while this request came in).
        raise HTTPException(404, "the result files of this job are missing; run it again")
    if fmt == "json":
        return FileResponse(path_json, media_type="application/json")
    if fmt == "npz":
        return FileResponse(path_npz, media_type="application/octet-stream", filename=f"{filename}.npz")
    try:
        arrays = read_npz(path_npz)
    except Exception:  # noqa: BLE001 - a damaged archive (BadZipFile, EOFError, a bad array header ...)
        raise FilesMissing("the result files of this job are damaged; run it again") from None
    headers = {"Content-Disposition": f'attachment; filename="{filename}.csv"'}
    if path_npz.stat().st_size * CSV_PER_NPZ_BYTE > gzip_max_bytes:
        headers["Cache-Control"] = "private, max-age=3600, no-transform"  # large: sent uncompressed
    return StreamingResponse(csv_rows(arrays), media_type="text/csv", headers=headers)


def _kind_file(directory, name: str, media_type: str, stem: str):
    """A result file a kind names for a format (:attr:`app.jobs.JobKind.result_files`)."""
    path = directory / name
    if not path.is_file():
        raise HTTPException(404, "the result files of this job are missing; run it again")
    suffix = name.rsplit(".", 1)[-1]
    return FileResponse(path, media_type=media_type, filename=None if suffix == "json" else f"{stem}.{suffix}")


def _partial_result(path, final: bool) -> Response | None:
    """A result rewritten while its job runs (a sweep's table) as one atomic rewrite left it (None if
    there is none yet).

    Read through one open file, not streamed from its path: the path may be replaced by a newer
    table between a stat (the Content-Length) and the read. Its ETag comes from the same open file.
    """
    try:
        with open(path, "rb") as fh:
            st = os.fstat(fh.fileno())
            data = fh.read()
    except FileNotFoundError:
        return None
    headers = {"ETag": f'"{st.st_mtime_ns:x}-{st.st_size:x}"'}
    if not final:
        headers["Cache-Control"] = "no-cache"
    return Response(data, media_type="application/json", headers=headers)


@router.get("/jobs/{job_id}", response_model=Job, responses=NOT_FOUND, operation_id="get_job")
def get_job(job_id: str, service: ServiceDep) -> Job:
    return Job.of(_job(service, job_id))


SWEEP_TABLE = (
    "A sweep's result is its table (`axleload.sweep/1`): one row per case, `complete` (every case has "
    "its final row) and `n_done` (cases finished). The table is readable as soon as the sweep runs and "
    "is kept up to date as its cases finish (rewritten atomically, about once a second at most): rows "
    "not finished yet are `\"status\": \"pending\"`. While the sweep is running (or dismissed, its "
    "unfinished rows being closed) the table is sent with `Cache-Control: no-cache` (revalidate every "
    "time: its ETag changes with each rewrite, an unchanged table is a 304); once the sweep is "
    "`successful` or `failed`, it never changes again and is cached as any finished result. Before the "
    "sweep starts there may be no table yet: 409. A sweep that stops early "
    "(dismissed, failed, interrupted by a restart) keeps the rows it finished; the others become "
    "`not_run`, with a `reason`. A successful case opens at `/api/jobs/{id}/cases/{index}` (its row's "
    "`result`) while the others still run.")


@router.get("/jobs/{job_id}/result", summary="The result: JSON (default), CSV (one row per step) or NPZ; "
            "a wim job's: JSON, CSV or markdown (md)",
            response_class=Response, responses=RESULT_RESPONSES, operation_id="get_result",
            description=SWEEP_TABLE)
def get_result(job_id: str, service: ServiceDep, format: Literal["json", "csv", "npz", "md"] = "json"):
    job = _job(service, job_id)
    kind = service.kind(job.kind)
    if kind.partial_result:
        if format not in kind.result_formats:
            raise _format_error(kind.format_refusal(format))
        # A sweep's table: partial while it runs, kept when some cases failed or it stopped. Running
        # (or dismissed, its unfinished rows being closed), it may change by the next read.
        partial = _partial_result(service.result_file(job_id), final=job.status in ("successful", "failed"))
        if partial is not None:
            return partial
    if job.status != "successful":
        raise HTTPException(409, f"job {job_id} is {job.status}; its result is not available"
                            + (f": {job.error}" if job.error else ""))
    if format not in kind.result_formats:
        raise _format_error(kind.format_refusal(format))
    if format in kind.result_files:
        return _kind_file(service.job_dir(job_id), *kind.result_files[format], f"axleload-{job_id[:8]}")
    return _result_response(service.result_file(job_id), service.result_file(job_id, "npz"), format,
                            f"axleload-{job_id[:8]}", service.settings.gzip_max_bytes)


@router.get("/jobs/{job_id}/cases/{index}", summary="The result of one case of a sweep", response_class=Response,
            responses={**RESULT_RESPONSES, **CASE_RESULT}, operation_id="get_case_result",
            description="A sweep keeps each case's summary (its table row); unless it ran with "
                        "`case_results: \"stored\"`, a case's full result is recomputed (same case, same seeds, "
                        "checked against its row) the first time it is fetched, and kept. A case opens as "
                        "soon as its row is in the table, while the sweep's other cases still run; a case of "
                        "a running sweep that has not finished yet is a 409 (ask again later), a case that "
                        "failed or was not run (the sweep stopped before it) a 404 saying so.")
def get_case_result(job_id: str, index: int, service: ServiceDep,
                    format: Literal["json", "csv", "npz"] = "json"):
    path = case_file(service, job_id, index)
    return _result_response(path, path.with_suffix(".npz"), format, f"axleload-{job_id[:8]}-{index}",
                            service.settings.gzip_max_bytes)


def case_file(service, job_id: str, index: int):
    """The result file of a sweep's finished case, recomputed if the sweep did not keep it (404, 409)."""
    job = _job(service, job_id)
    if job.kind != "sweep":
        raise HTTPException(404, f"job {job_id} is not a sweep")
    try:
        if not 0 <= index < 100_000:
            raise KeyError(index)
        return service.kind("sweep").case_result(job_id, index)
    except CasePending as exc:
        raise HTTPException(409, str(exc)) from None
    except CaseUnavailable as exc:
        raise HTTPException(404, str(exc)) from None
    except KeyError:
        raise HTTPException(404, f"sweep {job_id} has no case {index}") from None
    except CaseResultChanged as exc:
        raise HTTPException(409, str(exc)) from None


@router.get("/jobs/{job_id}/case", summary="The parameters a job was submitted with (its case, or its sweep)",
            responses=NOT_FOUND, operation_id="get_job_case")
def get_job_case(job_id: str, service: ServiceDep) -> dict:
    return service.submitted(_job(service, job_id, params=True))


@router.delete("/jobs/{job_id}", summary="Cancel an unfinished job (200, its worker stopped), or delete a finished "
               "one (204)", response_model=Job,
               responses={200: {"model": Job, "description": "Dismissed: it was queued or running"},
                          204: {"description": "Deleted, with its result files and uploads"}, **NOT_FOUND},
               operation_id="delete_job")
def delete_job(job_id: str, service: ServiceDep):
    _job(service, job_id)
    try:
        action, job = service.delete(job_id)
    except KeyError:  # deleted by another request meanwhile
        raise HTTPException(404, f"no job {job_id[:64]}") from None
    if action == "dismissed":
        return Job.of(job)
    return Response(status_code=204)


@router.post("/jobs/{job_id}/rerun", response_model=Job, status_code=201, summary="Run a job's parameters again",
             responses={**NOT_FOUND, **CREATED, 422: ERRORS[422]}, operation_id="rerun_job")
def rerun_job(job_id: str, service: ServiceDep, response: Response) -> Job:
    _job(service, job_id)
    return _created(service.rerun(job_id), response)
