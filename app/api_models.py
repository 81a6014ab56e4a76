"""Response bodies of the web API (requests use :mod:`app.schemas`)."""
from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, Field

from .jobs import registered
from .store import JobRecord


class DiskUse(BaseModel):
    """The data directory's disk: its use against its budget (AXLELOAD_MAX_DATA_BYTES) and the free space."""

    data_bytes: int = Field(description="Bytes of files under the data directory (walked every few seconds)")
    held_bytes: int = Field(description="Bytes the queued and running jobs are estimated to write")
    budget_bytes: int | None = Field(description="AXLELOAD_MAX_DATA_BYTES; null: no budget")
    budget_used: float | None = Field(description="(data + held) / budget; null without a budget")
    free_bytes: int = Field(description="Free bytes of the data directory's file system")


class Health(BaseModel):
    status: Literal["ok"] = "ok"
    version: str
    executor: str
    disk: DiskUse | None = None


class Problem(BaseModel):
    """An error that is not about a field (``detail`` is a sentence)."""

    detail: str


class FieldError(BaseModel):
    loc: list[str | int] = Field(description="Where: 'body' or 'query', then the path of the field")
    msg: str
    type: str | None = None
    input: Any = Field(None, description="A short excerpt of the offending value")


class ValidationProblem(BaseModel):
    """A request whose fields break the schema or a limit: every problem names its field."""

    detail: list[FieldError]


#: Error responses every operation may give (documented in the OpenAPI schema).
ERRORS: dict[int | str, dict] = {
    400: {"model": Problem, "description": "Host not served, or a body that cannot be read"},
    401: {"model": Problem, "description": "A bearer token is needed (AXLELOAD_API_TOKEN is set)"},
    403: {"model": Problem, "description": "A cross-origin request that changes data"},
    413: {"model": Problem, "description": "The request body is over the size limit"},
    422: {"model": ValidationProblem, "description": "A field breaks the schema or a work limit"},
    503: {"model": Problem, "description": "The job store is busy (locked by another process for over 30 s) or the "
                                          "work cannot be done now: try again after Retry-After"},
    507: {"model": Problem, "description": "No space left in the service's data directory: delete finished jobs"},
}
NOT_FOUND = {404: {"model": Problem, "description": "No such job (or case)"}}
CONFLICT = {409: {"model": Problem, "description": "The job has no result (yet): it is not successful"}}
#: A sweep's case recomputed on demand (its full result was not kept).
CASE_RESULT = {404: {"model": Problem, "description": "No such job or case, or the case failed or was not run "
                                                     "(the sweep stopped before it): the detail says which"},
               409: {"model": Problem, "description": "The case has not finished yet (its sweep is running: ask "
                                                     "again later), or its result, recomputed, no longer matches "
                                                     "the sweep's row (the engine changed since it ran): rerun the "
                                                     "sweep"},
               503: {"model": Problem, "description": "The case could not be recomputed now (its worker died, or it "
                                                     "took too long): try again"}}


#: OpenAPI links from a created job to what can be done with it (clients and fuzzers follow them).
JOB_LINKS = {name: {"operationId": op, "parameters": {"job_id": "$response.body#/id"}}
             for name, op in (("GetJob", "get_job"), ("GetResult", "get_result"), ("GetCase", "get_job_case"),
                              ("DeleteJob", "delete_job"), ("RerunJob", "rerun_job"))}
CREATED = {201: {"description": "Accepted: the job is queued (Location: its URL)", "links": JOB_LINKS},
           429: {"model": Problem, "description": "Too many jobs wait to run (AXLELOAD_MAX_QUEUED_JOBS): submit "
                                                  "again after Retry-After seconds",
                 "headers": {"Retry-After": {"schema": {"type": "integer"}, "description": "Seconds to wait"}}}}


class Modes(BaseModel):
    frequencies_hz: list[float]
    x: list[float] = Field(description="Grid along the span (m)")
    y: list[float] = Field(description="Grid across the width (m); [0] for a beam")
    shapes: list[list[list[float | None]]] = Field(description="[mode][y][x], m per unit modal coordinate")
    units: str


class InfluenceSurface(BaseModel):
    x: list[float] = Field(description="Grid along the span (m)")
    y: list[float] = Field(description="Grid across the width (m); [0] for a beam")
    values: list[list[float | None]] = Field(description="[y][x], response to a unit load (units)")
    units: str
    station: dict[str, Any]
    response: str
    method: str
    strain_formula: str | None = None


class Job(BaseModel):
    id: str
    kind: str = Field(description="What the job does: 'simulate', 'sweep', 'identify', ...")
    status: Literal["accepted", "running", "successful", "failed", "dismissed"]
    progress: float = Field(description="0–100")
    message: str
    error: str | None = Field(None, description="Why the job failed")
    created: datetime
    started: datetime | None = None
    finished: datetime | None = None
    summary: dict[str, Any] | None = Field(None, description="Per-axle errors and weights once successful")
    warnings: list[str] = Field(default_factory=list, description="Said of the request before it ran (its sensor "
                                "layout, checked before it was queued; a sweep's, case by case), kept while it "
                                "runs and after it ends")
    links: dict[str, str]

    @classmethod
    def of(cls, job: JobRecord) -> "Job":
        kind = registered().get(job.kind)
        formats, partial = (kind.result_formats, kind.partial_result) if kind is not None else (("json",), False)
        links = {"self": f"/api/jobs/{job.id}"}
        if job.status == "successful" or partial and job.summary is not None:
            links["result"] = f"/api/jobs/{job.id}/result"  # (a sweep's table, also when cases failed)
            for fmt in formats[1:]:  # (the first is the result link's own)
                links[fmt] = f"/api/jobs/{job.id}/result?format={fmt}"
        return cls(id=job.id, kind=job.kind, status=job.status, progress=job.progress, message=job.message,
                   error=job.error, created=job.created_at, started=job.started_at, finished=job.finished_at,
                   summary=job.summary, warnings=list(job.warnings), links=links)


class JobPage(BaseModel):
    items: list[Job]
    total: int
    offset: int
    limit: int


class PresetInfo(BaseModel):
    name: str
    description: str
    href: str
