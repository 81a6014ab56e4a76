"""What the dashboard shows beyond a result: record views, resolved cases, uploaded modes files.

* :func:`write_views` runs in the worker right after a simulated case and stores, next to the
  result, what the page draws but the result does not hold: every station's clean deflection split
  into its interaction and bridge-inertia parts (the paper's Fig. 4), the records the identification
  was given (noise included), their reconstruction from the identified forces and the residual, and
  the road profile under the wheels (Fig. 3).
* :func:`resolve_case` is the case the server would run, defaults filled in, or the reasons it
  would refuse it (as data, not as an HTTP error, so a form can ask on every edit).
* :func:`inspect_modes_file` reads a modes file the way a ``"modal"`` bridge will, and reports its
  extent and frequencies.
"""
from __future__ import annotations

import logging
from dataclasses import replace
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from core import write_json_atomic

from .errors import InputError

log = logging.getLogger(__name__)

VIEWS_SCHEMA = "axleload.views/1"
#: Road profile samples kept for the view (the wheels' path, evenly spaced).
ROAD_SAMPLES = 2000


def views_file(directory: Path, stem: str = "result") -> Path:
    return Path(directory) / f"{stem}.views.json"


def _listed(values) -> list:
    return [None if not np.isfinite(v) else float(v) for v in np.asarray(values, dtype=float)]


def compute_views(case, bridge, sim) -> dict:
    """The record views of one simulated crossing (see the module docstring).

    Parameters
    ----------
    case : core.case.Case
        The case that ran.
    bridge : core.bridge.base.ModalModel
        Its bridge model.
    sim : core.results.SimulationResult
        The simulation, with ``identification`` when the case identifies.

    Returns
    -------
    dict
        ``decomposition`` (per station, deflection in m: ``total``, ``inertia``, ``interaction``),
        ``records`` (per identification station, in the identification's response unit:
        ``measured``, ``reconstructed``, ``residual``), ``road`` (``x`` in m, ``elevation`` in m,
        upward positive) and notes on what could not be formed.
    """
    from core import inertia_response, measurements_from_simulation

    out: dict = {"schema": VIEWS_SCHEMA, "notes": []}
    decomposition = {}
    for st in case.stations:
        total = sim.stations[st.name].deflection_m
        inertia = inertia_response(bridge, st, sim.modal_acceleration)
        decomposition[st.name] = {"total": _listed(total), "inertia": _listed(inertia),
                                  "interaction": _listed(total - inertia)}
    out["decomposition"] = {"response": "deflection", "unit": "m", "stations": decomposition}

    ident = sim.identification
    if ident is not None:
        settings = replace(case.identification, strain_formula=case.settings.strain_formula)
        # The same seeded generator as the identification: the very records the method was given.
        meas = measurements_from_simulation(sim, settings)
        if settings.noise.level > 0 and settings.noise.seed is None:
            out["notes"].append("The noise has no seed: the noisy records shown are another realisation of "
                                "the same noise, not the one the method was given.")
        forces = [a.identified_force_n for a in ident.axles]
        if _other_model(case):
            out["records"] = record_views(bridge, case, settings, meas, None, None)
            out["notes"].append(OTHER_MODEL_NOTE)
        else:
            from core import simulated_paths

            # The paths the identification used: exact, or estimated from (simulated, seeded) detector hits.
            paths = simulated_paths(case.vehicles, sim.time_s, getattr(case, "kinematics", None))[0]
            out["records"] = record_views(bridge, case, settings, meas, paths, forces)

    road = getattr(sim, "road", None)
    xs = np.concatenate([np.asarray(a.position_x_m, dtype=float) for a in sim.axles]) if sim.axles else np.zeros(0)
    if road is not None and xs.size:
        lo, hi = float(np.min(xs)), float(np.max(xs))
        x = np.linspace(lo, hi, ROAD_SAMPLES) if hi > lo else np.array([lo])
        try:
            out["road"] = {"x": _listed(x), "elevation": _listed(road.elevation(x)), "unit": "m"}
        except ValueError as exc:  # a measured profile shorter than the window asked: say so
            out["notes"].append(f"road profile: {exc}")
    return out


#: Why a result's records come without their reconstruction.
OTHER_MODEL_NOTE = ("The identification used a model other than the simulating bridge (identification.model): "
                    "the records are shown as given, without a reconstruction.")


def _other_model(case) -> bool:
    model = getattr(case, "identification_model", None)
    return model is not None and not getattr(model, "is_simulating_model", False)


def record_views(bridge, case, settings, meas, paths, forces) -> dict:
    """The records an identification was given, their reconstruction from the identified forces, the residual.

    ``reconstructed = Σ_axles F·h + r_bridge`` (the influence values at each axle's position times
    its identified force, plus the bridge's own inertia/damping part the method subtracted), and
    ``residual = measured − reconstructed``; in the response's unit (m, or strain). With
    ``paths=None`` only the records are given.
    """
    from core import build_problem

    by_name = {s.name: s for s in case.stations}
    used = [by_name[n] for n in settings.stations]
    if paths is None:
        return {"response": settings.response, "unit": "m" if settings.response == "deflection" else "-",
                "stations": {st.name: {"measured": _listed(meas.responses[st.name])} for st in used}}
    problem = build_problem(bridge, used, meas, paths, settings, all_stations=case.stations)
    H = problem.H * problem.h_scale  # (n_t, n_s, n_a), physical influence values
    net = problem.R * problem.h_scale  # records minus the bridge's own (inertia, damping) part
    F = np.stack([np.nan_to_num(np.asarray(f, dtype=float), nan=0.0) for f in forces], axis=1)
    modelled = np.einsum("tsa,ta->ts", H, F)
    stations = {}
    for s, st in enumerate(used):
        measured = np.asarray(meas.responses[st.name], dtype=float)
        bridge_part = measured - net[:, s]
        stations[st.name] = {"measured": _listed(measured), "reconstructed": _listed(modelled[:, s] + bridge_part),
                             "residual": _listed(net[:, s] - modelled[:, s])}
    return {"response": settings.response, "unit": "m" if settings.response == "deflection" else "-",
            "stations": stations}


def write_measured_views(case, records, result: dict, out_dir, cache_dir=None) -> Path | None:
    """Record views of an identification from measured records (no decomposition or road: not measured)."""
    from core import AxlePath, modal_model

    try:
        bridge = modal_model(case.bridge, cache_dir=cache_dir)
        settings = replace(case.identification, strain_formula=case.settings.strain_formula)
        forces = [[np.nan if v is None else v for v in a["identified_force"]] for a in result["axles"]]
        # The paths the identification used are the result's (exact, or from the records' detector hits).
        paths = [AxlePath(vehicle=a["vehicle"], axle=a["axle"], position_x_m=np.asarray(a["position_x"], dtype=float),
                          wheel_y_m=tuple(case.vehicles[a["vehicle"]].wheel_y_m())) for a in result["axles"]]
        other = _other_model(case)
        views = {"schema": VIEWS_SCHEMA, "notes": [OTHER_MODEL_NOTE] if other else [],
                 "records": record_views(bridge, case, settings, records.measurements(settings),
                                         None if other else paths, None if other else forces)}
        return write_json_atomic(views, views_file(Path(out_dir)))
    except Exception:  # noqa: BLE001 - as write_views
        log.exception("record views of %s not written", out_dir)
        return None


def write_views(case, sim, out_dir, stem: str = "result", cache_dir=None) -> Path | None:
    """Compute and store :func:`compute_views` next to the result; a failure only loses the views."""
    from core import modal_model

    try:
        bridge = modal_model(case.bridge, cache_dir=cache_dir)
        return write_json_atomic(compute_views(case, bridge, sim), views_file(Path(out_dir), stem))
    except Exception:  # noqa: BLE001 - the result is written; the extra views must not fail the job
        log.exception("record views of %s/%s not written", out_dir, stem)
        return None


def resolve_case(body, check=None, redact=None) -> dict:
    """``{"valid": True, "case": ...}`` with every default filled in, or ``{"valid": False, "errors": [...]}``.

    ``check(case)``, when given, raises :class:`~app.errors.InputError` for what the service would
    refuse beyond the schema (files outside its directories or missing, a case over its size budget);
    the case returned is the one validated, as written (its files not resolved). ``redact(text)``
    cleans such a message as the service's 422s are.
    """
    from .routers import with_field_locs
    from .schemas import CaseSchema

    try:
        case = CaseSchema.model_validate(body)
    except ValidationError as exc:
        from .errors import encodable

        errors = [{"loc": [p if isinstance(p, int) else encodable(str(p)) for p in e["loc"]],
                   "msg": encodable(e["msg"]), "type": e["type"]}
                  for e in with_field_locs(exc.errors(include_url=False, include_context=False))]
        return {"valid": False, "errors": errors}
    if check is not None:
        try:
            check(case)
        except InputError as exc:
            from .errors import encodable

            msg = redact(exc.message) if redact is not None else encodable(exc.message)
            return {"valid": False, "errors": [{"loc": list(exc.loc), "msg": msg, "type": "value_error"}]}
    return {"valid": True, "case": case.model_dump(mode="json")}


def inspect_modes_file(path: Path) -> dict:
    """Read a modes file as a ``"modal"`` bridge would; its extent and frequencies.

    Raises
    ------
    core.errors.CaseError, ValueError
        When the file is not a valid modes file (the message names the offending part).
    """
    from core import read_modes

    model = read_modes(path)
    try:
        model.strains(np.array([model.length_m / 2]), np.array([model.width_m / 2]))
        strain = True
    except ValueError:  # neither strain shapes nor a bottom-fibre distance
        strain = False
    return {"length": float(model.length_m), "width": float(model.width_m), "n_modes": int(model.n_modes),
            "frequencies_hz": [float(f) for f in np.asarray(model.frequencies_hz)[:10]], "strain": strain}
