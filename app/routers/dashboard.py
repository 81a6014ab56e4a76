"""Endpoints the dashboard needs besides jobs: a case with its defaults filled in, a job's record
views, and the paper's Table 2 as a job."""
from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Body, HTTPException, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import FileResponse

from ..api_models import CASE_RESULT, CREATED, ERRORS, NOT_FOUND, Job, Problem
from ..dashboard import resolve_case, views_file
from ..deps import ServiceDep
from ..errors import InputError, ServiceUnavailable
from ..jobs.layout import layout_task, needs_modes, verdict
from ..schemas.requests import Table2RequestSchema
from . import FieldLocRoute
from .jobs import _created, case_file

router = APIRouter(prefix="/api", tags=["dashboard"], route_class=FieldLocRoute,
                   responses={**ERRORS, **NOT_FOUND})


@router.post("/cases/resolve", summary="The case the server would run, defaults filled in (or why it would refuse it)",
             description="Always 200: `{valid: true, case, warnings}` or `{valid: false, errors: [{loc, msg, type}]}`, "
                         "so a form can ask on every edit. Checks what a submission checks: the schema, the "
                         "files a case names (in the service's modes and models directories, and there), "
                         "the size limits, and the sensor layout (accelerometers the inertia term is fitted "
                         "to, axle detectors: on a worker, with the bridge's modes; a layout that cannot work "
                         "is an error, one that works poorly a warning naming the modes and where another "
                         "accelerometer would help). Runs no simulation, and does not count as a use of a "
                         "calibrated model file (retention).")
async def resolve(body: Annotated[dict[str, Any], Body()], request: Request, service: ServiceDep) -> dict:
    checked = {}

    def check(case):
        checked["case"] = service.check_case(case, touch=False)

    answer = await run_in_threadpool(resolve_case, body, check, service.redact)
    case = checked.get("case")
    if not answer["valid"] or case is None:
        return answer
    answer["warnings"] = []
    if needs_modes(case):
        data = case.model_dump(mode="json")
        try:
            layout = await service.compute("layout", data, layout_task, data, False,
                                           is_disconnected=request.is_disconnected)
            answer["warnings"] = verdict(layout)
        except InputError as exc:
            return {"valid": False, "errors": [{"loc": list(exc.loc), "msg": service.redact(exc.message),
                                                "type": "value_error"}]}
        except (ServiceUnavailable, ValueError, OSError) as exc:
            answer["warnings"] = [f"The sensor layout was not checked before the run ({service.redact(str(exc))}): "
                                  + "the run checks it first."]
    return answer


def _views(path):
    if not path.exists():
        raise HTTPException(404, "no record views for this result (jobs run before views were kept, or "
                                 "measured data: its records are in the result)")
    return FileResponse(path, media_type="application/json")


@router.get("/jobs/{job_id}/views", summary="Record views of a job: decomposition, noisy records, reconstruction, road",
            responses={409: {"model": Problem, "description": "The job is queued or running: its views come with its result"}})
def job_views(job_id: str, service: ServiceDep):
    job = service.get(job_id)
    if job is None:
        raise HTTPException(404, f"no job {job_id}")
    if job.status in ("accepted", "running"):  # not a 404: the job exists, and its views may come
        raise HTTPException(409, f"job {job_id} is {job.status}; its record views come with its result")
    return _views(views_file(service.job_dir(job_id)))


@router.get("/jobs/{job_id}/cases/{index}/views", summary="Record views of one case of a sweep",
            responses=CASE_RESULT)
def case_views(job_id: str, index: int, service: ServiceDep):
    case_file(service, job_id, index)  # (recomputed with its result if the sweep did not keep it)
    return _views(views_file(service.job_dir(job_id) / "cases", f"{index:05d}"))


@router.post("/reproductions/table2", response_model=Job, status_code=201, responses=CREATED,
             summary="Reproduce the paper's Table 2 (every row, deflection and strain) as one job")
def submit_table2(req: Table2RequestSchema, service: ServiceDep, response: Response) -> Job:
    return _created(service.submit("table2", req.resolved_seeds(), req.setting, req.presets), response)
