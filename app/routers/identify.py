"""Identification from measured records: a case file plus a measurements CSV."""
from __future__ import annotations

import csv
import io

from fastapi import APIRouter, File, Form, HTTPException, Response, UploadFile
from fastapi.exceptions import RequestValidationError

from core import CaseError
from core import read_records

from ..api_models import CREATED, ERRORS, Job
from ..deps import ServiceDep, SettingsDep
from ..schemas import CaseSchema
from . import FieldLocRoute, form_json
from .jobs import _created

router = APIRouter(prefix="/api", tags=["identify"], route_class=FieldLocRoute, responses=ERRORS)


def _case_and_records(settings, case: str, measurements: UploadFile) -> tuple[CaseSchema, str]:
    """The multipart form's case (validated) and measurements CSV text (checked now, not in the job)."""
    case_model = form_json(case, CaseSchema, "case")
    raw = measurements.file.read(settings.max_upload_bytes + 1)
    if len(raw) > settings.max_upload_bytes:
        raise HTTPException(413, f"measurements: larger than {settings.max_upload_bytes} bytes")
    try:
        text = raw.decode("utf-8-sig")
        records_match(case_model, read_records(io.StringIO(text)))  # refuse a bad file now, not in the job
    except UnicodeDecodeError:
        raise RequestValidationError([{"loc": ("body", "measurements"), "msg": "not UTF-8 text",
                                       "type": "value_error"}]) from None
    except CaseError as exc:
        raise RequestValidationError([{"loc": ("body", "measurements"), "msg": exc.message,
                                       "type": "value_error"}]) from None
    except csv.Error as exc:  # a cell over the csv module's field limit (128 KB), a NUL byte, ...
        raise RequestValidationError([{"loc": ("body", "measurements"), "msg": f"not a readable CSV file ({exc})",
                                       "type": "value_error"}]) from None
    return case_model, text


def records_match(case: CaseSchema, records) -> None:
    """Refuse records whose columns name a station the case does not have (a :class:`CaseError` at
    ``measurements``). (A column the identification needs and the file lacks fails the job, naming it.)"""
    names = {s.name for s in case.stations}
    unknown = sorted({station for station, _ in records.channels if station not in names})
    if unknown:
        raise CaseError("measurements", f"columns of stations the case does not have: {', '.join(unknown[:10])}"
                        f"{' …' if len(unknown) > 10 else ''}; the case's stations are "
                        f"{', '.join(sorted(names)[:20]) or 'none'}")


@router.post("/identify", response_model=Job, status_code=201, responses={**ERRORS, **CREATED},
             operation_id="submit_identify",
             summary="Identify axle loads from measured records (multipart: case JSON text + measurements CSV)")
def identify(service: ServiceDep, settings: SettingsDep, response: Response,
                   case: str = Form(description="The case file (JSON text) with an identification block"),
                   measurements: UploadFile = File(description="Measurements CSV (docs/measurements-format.md)")):
    case_model, text = _case_and_records(settings, case, measurements)
    return _created(service.submit("identify", case_model, text), response)


@router.post("/calibrations/records", response_model=Job, status_code=201, responses={**ERRORS, **CREATED},
             summary="Calibrate the identification model from a measured crossing of the case's (weighed) "
                     "vehicles (multipart: case JSON text + measurements CSV)")
def calibrate_from_records(service: ServiceDep, settings: SettingsDep, response: Response,
                           case: str = Form(description="The case file (JSON text): bridge, stations, "
                                                        "identification with the model to calibrate; its "
                                                        "vehicles are the weighed trucks"),
                           measurements: UploadFile = File(description="Measurements CSV of the calibration "
                                                                       "crossing (with detector hits for "
                                                                       "detector kinematics)")):
    case_model, text = _case_and_records(settings, case, measurements)
    return _created(service.submit("calibrate", case_model, text), response)
