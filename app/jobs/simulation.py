"""Simulate (and identify) one case: ``POST /api/jobs``, job kind ``simulate``.

The result is the run's document (``result.json``, ``result.npz``) and its record views. The case's
sensor layout is checked before the job is queued (:mod:`app.jobs.layout`): a layout that cannot
work is a 422, a warning comes back in the new job's ``message`` (and again in the result's
``identification.warnings``).
"""
from __future__ import annotations

from ..budget import Limits
from ..disk import check_written
from ..errors import InputError
from ..schemas import CaseSchema
from ..tasks import Throttle, bridge_model, deliver, materialised, started, views_dir
from .base import JobKind, register
from .layout import check_submitted, warned


@register
class Simulation(JobKind):
    name = "simulate"
    result_formats = ("json", "csv", "npz")

    def submit(self, case: CaseSchema):
        service = self.service
        case = service.check_case(case)
        check_crossing(case)
        check_rk4_steps(case, service.limits)
        data = case.model_dump(mode="json")
        warnings = check_submitted(service, case, data)
        attachments = service.attachments(data)
        job = self.create({"case": data}, data)
        job = warned(service, job, warnings)
        self.launch(job, run_case_task, data, service.out_dir(job.id), service.cache_dir, "result", attachments,
                    service.limits.as_dict())
        return job

    def rerun(self, job):
        return self.submit(CaseSchema.model_validate(job.params["case"]))


def check_crossing(case: CaseSchema, prefix: str = "") -> None:
    """A simulated crossing of a deck the case states (beam, plate) refused before it is queued, as the
    engine would refuse it: a vehicle starting beyond the deck, or stopping on it (a deceleration that ends
    its travel before its last axle is off). (A measured record's vehicle may stop: this is the simulation's.)"""
    from core import CaseError, crossing_duration_s

    length = getattr(case.bridge, "length", None)
    if length is None:
        return  # a modes file: its length is known once read, and the run checks it
    try:
        crossing_duration_s([v.to_core() for v in case.vehicles], length)
    except CaseError as exc:
        raise InputError(prefix + exc.field, exc.message) from None


def check_rk4_steps(case: CaseSchema, limits, prefix: str = "") -> None:
    """RK4's sub-steps held to the service's limits before the job is queued, where the modes are a closed
    form (a simply supported beam: no eigen-solve in the web process); other bridges are checked as their
    run starts (:func:`bounded`), and the run's coupled check may add sub-steps to these."""
    from core import CaseError

    bridge = case.bridge
    if case.solver.integrator != "rk4" or getattr(bridge, "kind", None) != "beam" or bridge.has_options:
        return
    core_case = bounded(case.to_core(), limits)
    try:
        core_case.settings.check_steps(core_case.bridge.build(), core_case.vehicles)
    except CaseError as exc:
        raise InputError(prefix + exc.field, exc.message) from None


def run_case_task(case_data: dict, out_dir: str | None, cache_dir: str | bool, stem: str = "result",
                  attachments: dict[str, bytes] | None = None, limits: dict | None = None,
                  progress=None) -> dict:
    """Simulate (and identify) one case; returns ``{"summary": ...}`` (plus ``"files"`` without out_dir).

    ``limits`` (:class:`~app.budget.Limits` as a dict): the budget a modes-file bridge is checked
    against once the file is read (a beam or plate case was costed before it was submitted).
    """
    from ..dashboard import write_views

    started(progress)
    with materialised(case_data, attachments) as data:
        case, sim = simulated(data, cache_dir, limits, Throttle(progress))
        result = sim.to_dict()
        with views_dir(out_dir) as views:
            write_views(case, sim, views.path, stem, cache_dir)  # what the dashboard draws beyond the result
        check_written(out_dir, "its record views")  # (written by the views writer, not store_files)
    return deliver(result, out_dir, stem, views.files)


def simulated(data: dict, cache_dir: str | bool, limits: dict | None, progress=None):
    """A validated case (as a core case) and its simulation; a modes-file bridge is checked against
    ``limits`` once its file is read."""
    from core import run_case

    from ..budget import check_model

    schema_case = CaseSchema.model_validate(data)
    case = schema_case.to_core()
    model = bridge_model(case.bridge, cache_dir)
    if limits:
        if data["bridge"].get("kind") == "modal":
            check_model(schema_case, Limits(**limits), model)
        case = bounded(case, Limits(**limits))
    return case, run_case(case, progress=progress, cache_dir=cache_dir)


def bounded(case, limits):
    """``case`` with its solver held to the service's work limits, RK4's sub-steps counted: a time step
    too coarse for RK4 is integrated in sub-steps (:func:`core.simulate`), which the costing before
    submission, not knowing the modes, could not count."""
    from dataclasses import replace

    return replace(case, settings=bounded_solver(case.settings, limits))


def bounded_solver(settings, limits):
    """Solver settings (:class:`core.SolverSettings`) held to the service's ``limits`` (a
    :class:`~app.budget.Limits` or its dict; None: as they are): every simulation a job runs, whatever its
    kind, is refused at ``solver.time_step`` over ``AXLELOAD_MAX_TIME_STEPS`` or ``AXLELOAD_MAX_SOLVER_WORK``
    (RK4's sub-steps counted) instead of running on to the solver's own default bound."""
    from dataclasses import replace

    if limits is None:
        return settings
    if isinstance(limits, dict):
        limits = Limits(**limits)
    return replace(settings, max_time_steps=limits.max_time_steps, max_work=limits.max_solver_work)
