"""Calibrated model files: a finished calibration job's model saved into ``<data_dir>/models/``, listed
and deleted.

A case over the API names such a file as ``identification.model.file`` (relative to that directory);
the dashboard saves a calibration's result here to use it in the case in its form. With
``AXLELOAD_RETENTION_DAYS`` set, files neither saved nor named by a submitted job for that long are
deleted by the service's upkeep (:meth:`app.service.JobService.maintain`).
"""
from __future__ import annotations

import json
from datetime import datetime, timezone

from fastapi import APIRouter, HTTPException, Response
from pydantic import BaseModel, Field

from core import write_json_atomic

from ..api_models import ERRORS, NOT_FOUND, Problem
from ..deps import ServiceDep
from ..errors import FilesMissing
from ..schemas import CALIBRATED_MODEL_SCHEMA
from . import FieldLocRoute

router = APIRouter(prefix="/api/models", tags=["calibrated models"], route_class=FieldLocRoute, responses=ERRORS)
MODEL_NOT_FOUND = {404: {"model": Problem, "description": "No calibrated model file of that name"}}


class SavedModel(BaseModel):
    """A calibrated model file saved from a calibration job."""

    name: str = Field(description="The file's name in the models directory: a case's identification.model.file")
    job: str = Field(description="The calibration job it came from")
    factors: dict | None = Field(description="The model after calibration (stiffness_factor, mass_factor, ...)")


class ModelFile(BaseModel):
    """A calibrated model file in the models directory."""

    name: str = Field(description="The file's name: what a case gives as identification.model.file")
    size_bytes: int = Field(description="Its size (bytes)")
    modified_at: datetime = Field(description="When it was last saved or named by a submitted job (UTC); "
                                              "retention counts from here")
    factors: dict | None = Field(None, description="The model after calibration (stiffness_factor, mass_factor, "
                                                   "...), when the file is a calibrated model file")
    job: str | None = Field(None, description="The calibration job it was saved from; none for a file written by "
                                              "'axleload calibrate' or placed by hand")
    saved_at: datetime | None = Field(None, description="When it was saved from that job (UTC)")
    response: str | None = Field(None, description="The records it was calibrated on: deflection or strain")
    stations: list[str] = Field(default_factory=list, description="The stations it holds a calibrated influence "
                                                                  "line for")
    bridge_kind: str | None = Field(None, description="The kind of the model's bridge (plate, beam, modal)")
    runs: int | None = Field(None, description="Crossings of weighed trucks it was calibrated with (count)")
    residual_percent: float | None = Field(None, description="Misfit of the records by the calibrated model (%)")
    error: str | None = Field(None, description="Why the file is not a usable calibrated model file, if it is not")


def _model_file(path) -> dict:
    stat = path.stat()
    row = {"name": path.name, "size_bytes": stat.st_size,
           "modified_at": datetime.fromtimestamp(stat.st_mtime, timezone.utc)}
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return {**row, "error": "not a JSON file"}
    if not isinstance(doc, dict) or doc.get("schema") != CALIBRATED_MODEL_SCHEMA:
        return {**row, "error": f"not a calibrated model file (schema {CALIBRATED_MODEL_SCHEMA!r})"}
    return {**row, **_contents(doc)}


def _instant(value) -> datetime | None:
    """An ISO 8601 time the file gives, or None when it gives none (or not one that reads as a time)."""
    try:
        return datetime.fromisoformat(value) if isinstance(value, str) else None
    except ValueError:
        return None


def _contents(doc: dict) -> dict:
    """What a calibrated model file holds, for the listing: None (or no stations) where it does not say."""
    def entry(value, kind):
        return value if isinstance(value, kind) and not isinstance(value, bool) else None

    source = doc.get("saved_from") if isinstance(doc.get("saved_from"), dict) else {}
    calib = doc.get("calibration") if isinstance(doc.get("calibration"), dict) else {}
    bridge = doc.get("bridge") if isinstance(doc.get("bridge"), dict) else {}
    stations = doc.get("stations") if isinstance(doc.get("stations"), list) else []
    return {"factors": entry(doc.get("model"), dict), "job": entry(source.get("job"), str),
            "saved_at": _instant(source.get("saved_at")), "response": entry(doc.get("response"), str),
            "stations": [s["name"] for s in stations if isinstance(s, dict) and isinstance(s.get("name"), str)],
            "bridge_kind": entry(bridge.get("kind"), str), "runs": entry(calib.get("runs"), int),
            "residual_percent": entry(calib.get("residual_percent"), (int, float))}


@router.get("", response_model=list[ModelFile], operation_id="list_calibrated_models",
            summary="The calibrated model files in the models directory, newest first")
def list_calibrated_models(service: ServiceDep) -> list[dict]:
    rows = []
    for path in service.model_files():
        try:
            rows.append(_model_file(path))
        except FileNotFoundError:  # deleted meanwhile
            continue
    return sorted(rows, key=lambda r: (r["modified_at"], r["name"]), reverse=True)


@router.delete("/{name}", status_code=204, response_class=Response, operation_id="delete_calibrated_model",
               summary="Delete a calibrated model file (a job that names it afterwards fails, saying so)",
               responses={204: {"description": "Deleted"}, **MODEL_NOT_FOUND})
def delete_calibrated_model(name: str, service: ServiceDep) -> Response:
    # Only a name the listing shows: nothing outside the directory is reachable from the path.
    match = next((p for p in service.model_files() if p.name == name), None)
    if match is None:
        raise HTTPException(404, f"no calibrated model file {name[:120]!r}")
    match.unlink(missing_ok=True)
    return Response(status_code=204)


@router.post("/from-job/{job_id}", status_code=201, response_model=SavedModel, operation_id="save_calibrated_model",
             summary="Save a finished calibration job's model as a file a case can name (identification.model.file)",
             responses={**NOT_FOUND,
                        409: {"model": Problem, "description": "Not a calibration job, or not successful"}})
def save_calibrated_model(job_id: str, service: ServiceDep) -> dict:
    job = service.get(job_id)
    if job is None:
        raise HTTPException(404, f"no job {job_id}")
    if job.kind != "calibrate":
        raise HTTPException(409, f"job {job_id} is a {job.kind} job, not a calibration")
    if job.status != "successful":
        raise HTTPException(409, f"calibration {job_id} is {job.status}; it has no model to save")
    try:
        doc = json.loads(service.result_file(job_id).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        raise FilesMissing(f"the result file of calibration {job_id} is missing or damaged; run it again") from None
    if not isinstance(doc, dict) or doc.get("schema") != CALIBRATED_MODEL_SCHEMA:
        raise HTTPException(409, f"calibration {job_id} did not write a calibrated model file")
    name = f"calibration-{job_id[:12]}.json"
    # Which job and when, for the listing (a loader reads only the model's own keys). The same job always
    # saves to the same name (idempotent); written whole or not at all.
    doc["saved_from"] = {"job": job_id, "saved_at": datetime.now(timezone.utc).isoformat()}
    write_json_atomic(doc, service.models_dir / name)
    return {"name": name, "job": job_id, "factors": doc.get("model")}
