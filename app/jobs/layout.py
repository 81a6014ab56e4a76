"""A case's sensor layout checked before its run, on a worker: the web process builds no modes.

core's checks before a run (:func:`core.check_case_layout`: the accelerometers' modal fit, the
stations against the axles, the detectors every axle passes) need the bridge's modes; a plate's
are an eigen-solve, work the web process does not do. So the check is one small task on the plot
worker (the modes from the shared modes cache, or built there and left in it for the job that
follows), for a submission (:func:`check_submitted`: ``POST /api/jobs`` and ``/api/identify``
refuse with a 422, or return the warnings with the job; ``POST /api/calibrations`` the same; a sweep's
distinct layouts in one task, :func:`check_sweep`) and for the form's "Before you run"
(``POST /api/cases/resolve``, through the service's cached computations). Only cases whose checks
need the modes go to a worker (:func:`needs_modes`); the rest the schema has checked already.
"""
from __future__ import annotations

import json
import logging
from dataclasses import replace

from ..errors import InputError
from ..schemas import CaseSchema
from ..tasks import bridge_model, materialised, started

log = logging.getLogger(__name__)

#: Longest wait (s) of a submission for its layout check (at most ``modal_timeout_s``): the plot worker may be
#: busy (on Dask it is the jobs' own cluster); past it the job is queued unchecked and checks as it starts.
SUBMIT_WAIT_S = 20.0
#: What a job's message says before its warnings (``Job.message`` of the 201 answer).
WARNED = "accepted, with a warning on its sensor layout (checked before the run): "


def needs_modes(case: CaseSchema, measured: bool = False) -> bool:
    """Whether the case's layout checks need the bridge's modes: accelerometers the inertia term is
    fitted to, or (simulated runs) axle detectors, checked against the run's time axis."""
    ident = case.identification
    if ident is None:
        return False
    if ident.inertia == "sensors" and ident.accelerometers:
        return True
    kinematics = getattr(ident, "kinematics", None)
    return not measured and kinematics is not None and getattr(kinematics, "source", "exact") == "detectors"


def layout_task(case_data: dict, measured: bool, cache_dir: str | bool, attachments: dict[str, bytes] | None = None,
                progress=None) -> bytes:
    """The layout checks of a case, as JSON: ``{"warnings": [...]}`` or ``{"refused": {field, message}}``."""
    from core import CaseError, check_case_layout

    started(progress)  # (on the plot worker, its time budget counts from here: AXLELOAD_PLOT_TIME_S)
    with materialised(case_data, attachments) as data:
        case = CaseSchema.model_validate(data).to_core()
        bridge = bridge_model(case.bridge, cache_dir)
    try:
        answer = {"warnings": check_case_layout(bridge, case, measured=measured)}
    except CaseError as exc:
        answer = {"refused": {"field": exc.field, "message": exc.message}}
    return json.dumps(answer).encode()


def layouts_task(cases: list[dict], cache_dir: str | bool, attachments: dict[str, bytes] | None = None,
                 progress=None) -> bytes:
    """:func:`layout_task` of several cases (a sweep's distinct layouts), as a JSON list of answers."""
    started(progress)
    return json.dumps([json.loads(layout_task(c, False, cache_dir, attachments)) for c in cases]).encode()


def _needs_modes_data(case: dict) -> bool:
    """:func:`needs_modes` of a validated case's JSON (a sweep's expanded case: not validated again here)."""
    ident = case.get("identification") or {}
    return bool(ident.get("inertia") == "sensors" and ident.get("accelerometers")
                or (ident.get("kinematics") or {}).get("source") == "detectors")


def _layout_key(case: dict) -> str:
    """What a case's layout checks see of it: without its seeds (the road's and the noise's), and, unless
    its axle paths come from detectors (checked against the vehicles and the run's time axis), without
    its vehicles, road and solver: the accelerometers' fit sees only the bridge and the stations. (The
    stations against the axles are the schema's check, and every case's again as it runs.)"""
    case = json.loads(json.dumps(case))
    (case.get("road") or {}).pop("seed", None)
    ident = case.get("identification") or {}
    (ident.get("noise") or {}).pop("seed", None)
    if (ident.get("kinematics") or {}).get("source") != "detectors":
        for part in ("vehicles", "road", "solver"):
            case.pop(part, None)
    return json.dumps(case, sort_keys=True)


def _cases_text(indices: list[int]) -> str:
    shown = ", ".join(str(i) for i in indices[:10]) + (" …" if len(indices) > 10 else "")
    return f"case{'s' if len(indices) > 1 else ''} {shown}"


def check_sweep(service, cases: list[dict]) -> tuple[list[str] | None, tuple[list[int], str, str] | None]:
    """A sweep's layout checks before it is queued: each distinct layout once (the cases' seeds aside), all
    in one task on the plot worker, waited for at most :data:`SUBMIT_WAIT_S` (:func:`_layout_key`).

    Returns the warnings, each saying which cases (by index) it is about, and the first refusal: the
    cases whose layout cannot work (indices, field, message; the sweep refuses them as any invalid
    case), or None. The warnings are None when the check could not be made here (the cases then
    check their layouts as they run, and fail there if they must).
    """
    groups: dict[str, list[int]] = {}
    for i, c in enumerate(cases):
        if _needs_modes_data(c["case"]):
            groups.setdefault(_layout_key(c["case"]), []).append(i)
    if not groups:
        return [], None
    firsts = [cases[indices[0]]["case"] for indices in groups.values()]
    attachments: dict[str, bytes] = {}
    for c in firsts:
        attachments.update(service.attachments(c) or {})
    future = service.plot_runner.submit(layouts_task, firsts, service.cache_dir, attachments or None)
    try:
        answers = json.loads(future.result(timeout=min(SUBMIT_WAIT_S, service.settings.modal_timeout_s)))
    except Exception as exc:  # noqa: BLE001 - a timeout, a lost worker, modes that would not build
        service.plot_runner.cancel(future)
        log.info("layouts of a submitted sweep not checked before queueing (%s: %s)", type(exc).__name__, exc)
        return None, None
    for indices, answer in zip(groups.values(), answers):
        if answer.get("refused"):
            refused = answer["refused"]
            same = [i for ix, a in zip(groups.values(), answers) if a.get("refused") == refused for i in ix]
            return [], (sorted(same), refused["field"], refused["message"])
    by_text: dict[str, list[int]] = {}
    for indices, answer in zip(groups.values(), answers):
        for warning in answer.get("warnings") or []:
            by_text.setdefault(warning, []).extend(indices)
    return [f"{_cases_text(sorted(indices))}: {text}" for text, indices in by_text.items()], None


def verdict(data: bytes, prefix: str = "") -> list[str]:
    """The warnings of :func:`layout_task`'s answer; a refusal raised as :class:`InputError` at ``prefix + field``."""
    answer = json.loads(data)
    refused = answer.get("refused")
    if refused:
        raise InputError(prefix + refused["field"], refused["message"])
    return list(answer.get("warnings") or [])


def check_submitted(service, case: CaseSchema, case_data: dict, measured: bool = False,
                    prefix: str = "") -> list[str] | None:
    """A submission's layout checks on the plot worker, waited for (at most :data:`SUBMIT_WAIT_S`).

    Returns the warnings ([] when the case needs no modes to check); raises :class:`InputError` for a
    layout that cannot work. None when the check could not be made here (the worker took too long,
    died, or could not build the modes): the job then checks its layout as its first stage, and
    fails there, before simulating, if it must.
    """
    if not needs_modes(case, measured):
        return []
    future = service.plot_runner.submit(layout_task, case_data, measured, service.cache_dir,
                                        service.attachments(case_data))
    try:
        data = future.result(timeout=min(SUBMIT_WAIT_S, service.settings.modal_timeout_s))
    except Exception as exc:  # noqa: BLE001 - a timeout, a lost worker, modes that would not build
        service.plot_runner.cancel(future)
        log.info("layout of a submitted case not checked before queueing (%s: %s)", type(exc).__name__, exc)
        return None
    return verdict(data, prefix)


#: What a calibration's warning says before an accelerometer layout an identification would refuse.
CALIBRATION_ACCELEROMETERS = ("the calibration itself does not use the accelerometers (it fits the static influence, "
                              "inertia 'none'), but an identification with this case would be refused: ")


def check_calibration(service, case: CaseSchema, case_data: dict, measured: bool = False,
                      prefix: str = "") -> list[str] | None:
    """:func:`check_submitted` for a calibration (``POST /api/calibrations``, ``/api/calibrations/records``).

    A calibration fits the static influence (inertia "none", no accelerometers): accelerometers that
    cannot work do not stop it, and come back as a warning saying that an identification with the case
    would be refused; the other refusals (detectors some axle does not pass) stand.
    """
    try:
        return check_submitted(service, case, case_data, measured, prefix)
    except InputError as exc:
        if exc.field != prefix + "identification.accelerometers":
            raise
        return [CALIBRATION_ACCELEROMETERS + exc.message]


def warned(service, job, warnings: list[str] | None):
    """A new job with the layout's warnings, before it is launched: its ``warnings`` (kept while it runs
    and after, when its message has moved on) and its message (after :data:`WARNED`); ``job`` itself
    when there are none."""
    if not warnings:
        return job
    message = WARNED + " ".join(warnings)
    service.store.update(job.id, only_if_status=("accepted",), message=message, warnings=list(warnings))
    return replace(job, message=message, warnings=tuple(warnings))
