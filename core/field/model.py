"""Field-realistic identification: a model that is not the truth, measured kinematics, calibration.

Three things separate a field installation from the idealised inverse problem:

1. **The identification model is not the bridge.** :class:`IdentificationModel` names another bridge
   specification and/or perturbation factors (:class:`~core.bridge.perturb.ModelError`) of the
   simulated one. Without it the identification uses the simulating model itself, and every
   result says so in words.
2. **Axle paths come from axle detectors** (:class:`KinematicsSpec`, :mod:`core.field.detectors`): speed,
   acceleration and spacings estimated from hit times; the lateral position is the vehicle's lane
   as the case states it.
3. **Calibration with a known truck** (:func:`calibrate`): from crossings of vehicles whose static
   axle loads are known (weighed), the model's global stiffness factor (least squares on low-passed
   records), its mass factor and damping (frequencies of the free vibration after the truck has
   left), and each station's static influence line along the truck's lane (the matrix method) are
   estimated. The updated model, or the influence lines alone (:class:`LineInfluence`, no modes),
   then identify other vehicles.
"""
from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from . import calibration as cal
from ..bridge.base import ModalModel
from ..bridge.cache import modal_model
from ..bridge.perturb import ModelError, ScaledModalModel, perturbed_spec
from .detectors import DetectorHits, DetectorSpec, KinematicsEstimate, estimate, simulate_hits
from ..errors import CaseError
from ..identification import (IdentificationSettings, Measurements, build_problem, identify,
    measurements_from_simulation)
from ..vehicles.kinematics import AxlePath, axle_entry_exit_s, axle_paths
from ..simulation.solver import simulate

log = logging.getLogger(__name__)

KINEMATICS_SOURCES = ("exact", "detectors")
#: The study's and the docs' documented calibration run: the case's truck at 5 m/s (a crawl run, so
#: that the truck's own bounce averages out; see docs/method.md for the measured effect of speed).
CALIBRATION_SPEED_M_S = 5.0
#: Free vibration simulated after a calibration crossing, for the frequencies (s).
CALIBRATION_FREE_VIBRATION_S = 1.0


@dataclass(frozen=True)
class KinematicsSpec:
    """Where the axle paths come from: the simulation ("exact") or axle detectors."""

    source: str = "exact"
    detectors: DetectorSpec | None = None

    def __post_init__(self):
        if self.source not in KINEMATICS_SOURCES:
            raise CaseError("identification.kinematics.source", f"must be one of {KINEMATICS_SOURCES}, "
                            f"got {self.source!r}")
        if self.source == "detectors" and self.detectors is None:
            raise CaseError("identification.kinematics.positions", "detector kinematics need detector positions")


@dataclass(frozen=True)
class CalibrationSpec:
    """Calibration runs: each vehicle crosses the (true) bridge alone; its static loads are taken as weighed."""

    vehicles: tuple
    free_vibration_s: float = CALIBRATION_FREE_VIBRATION_S


@dataclass(frozen=True)
class IdentificationModel:
    """The model the identification uses (the case file's ``identification.model``).

    Attributes
    ----------
    bridge : bridge spec or None
        Another bridge specification (mesh, modes file, ...); None: the simulated bridge's spec.
    error : ModelError
        Factors applied to that spec (stiffness, mass, damping, modes, mesh).
    calibration : CalibrationSpec or None
        Calibrate the model with these known vehicles before identifying.
    influence_lines : dict or None
        Station name → list of :class:`~core.field.calibration.InfluenceLine` (one per lane): identify
        through these lines alone, with no modes (``inertia`` must be "none").
    source : str or None
        Where the model came from, in words (a calibrated model file's name).
    """

    bridge: object | None = None
    error: ModelError = ModelError()
    calibration: CalibrationSpec | None = None
    influence_lines: dict | None = None
    source: str | None = None

    @property
    def is_simulating_model(self) -> bool:
        return (self.bridge is None and self.error.is_identity and self.calibration is None
                and self.influence_lines is None)


def model_label(model: IdentificationModel | None, calibrated: bool = False) -> str:
    """The identification model in words, for results and tables."""
    from ..simulation.results import MODEL_NOT_GIVEN

    if model is None or model.is_simulating_model:
        return MODEL_NOT_GIVEN
    if model.influence_lines is not None:
        return f"calibrated influence lines only (no modes){'' if model.source is None else ' from ' + model.source}"
    parts = ["another bridge model" if model.bridge is not None else None,
             None if model.error.is_identity else model.error.describe()]
    text = "; ".join(p for p in parts if p) or "the simulated bridge's specification"
    if model.source:
        text += f" (from {model.source})"
    return text + ("; calibrated with a known truck" if calibrated else "")


def build_model(model: IdentificationModel | None, case_bridge_spec, cache_dir=None, truth: ModalModel | None = None,
                error: ModelError | None = None) -> ModalModel:
    """The identification model's modes: the spec (the case's or the model's own) with the error applied."""
    if model is None or (model.is_simulating_model and error is None):
        return truth if truth is not None else modal_model(case_bridge_spec, cache_dir=cache_dir)
    spec = model.bridge if model.bridge is not None else case_bridge_spec
    err = model.error if error is None else error
    try:
        pert = perturbed_spec(spec, err)
    except TypeError:
        return ScaledModalModel(modal_model(spec, cache_dir=cache_dir), err)
    return modal_model(pert, cache_dir=cache_dir)


# ------------------------------------------------------------------------------------------------
# Kinematics


def detector_paths(vehicles: Sequence, time_s: np.ndarray, hits: Sequence[DetectorHits]):
    """Axle paths estimated from detector hits, and the estimates (one per vehicle)."""
    estimates = [estimate(h) for h in hits]
    paths = []
    for iv, veh in enumerate(vehicles):
        est = estimates[iv]
        x = est.positions(time_s)
        if x.shape[1] != veh.linear_model().n_axles:
            raise CaseError("identification.kinematics", f"vehicle {iv}: the detectors saw {x.shape[1]} axles, "
                            f"the case's vehicle has {veh.linear_model().n_axles}")
        for a in range(x.shape[1]):
            paths.append(AxlePath(vehicle=iv, axle=a, position_x_m=x[:, a], wheel_y_m=veh.wheel_y_m()))
    return paths, estimates


def kinematics_report(vehicles: Sequence, estimates: Sequence[KinematicsEstimate] | None, spec: KinematicsSpec,
                      true_known: bool = True) -> dict:
    """The kinematics block of a result: the source, and estimated next to true speed and spacings."""
    from ..simulation.results import KINEMATICS_EXACT

    if spec.source == "exact" or estimates is None:
        return {"source": "exact", "label": KINEMATICS_EXACT}
    d = spec.detectors
    rows = []
    for iv, (veh, est) in enumerate(zip(vehicles, estimates)):
        row = est.to_dict()  # speed_m_s is the speed at t_ref_s, the mean hit time
        if true_known:
            offsets = np.asarray(veh.linear_model().axle_offsets_m, dtype=float)
            true_v = float(veh.speed_at(est.t_ref_s))
            row["true_speed_m_s"] = true_v
            row["true_acceleration_m_s2"] = float(veh.acceleration_m_s2)
            row["true_spacings_m"] = np.diff(offsets).tolist()
            row["speed_error_percent"] = 100.0 * (est.speed_m_s - true_v) / true_v
            row["spacing_errors_m"] = (est.spacings_m - np.diff(offsets)).tolist()
        rows.append(row)
    return {"source": "detectors", "label": f"axle detectors at x = {list(d.positions_m)} m, resolution "
            f"{1e3 * d.resolution_s:g} ms, jitter {1e3 * d.jitter_s:g} ms", "positions_m": list(d.positions_m),
            "resolution_s": d.resolution_s, "jitter_s": d.jitter_s, "vehicles": rows}


def simulated_paths(vehicles, time_s, kin: KinematicsSpec | None):
    """Axle paths of a simulated run: exact, or from simulated detector hits. Returns (paths, estimates, hits)."""
    if kin is None or kin.source == "exact":
        return axle_paths(vehicles, time_s), None, None
    hits = simulate_hits(vehicles, kin.detectors)
    paths, estimates = detector_paths(vehicles, time_s, hits)
    return paths, estimates, hits


# ------------------------------------------------------------------------------------------------
# Influence lines as the identification's influence model


class SpanOnly(ModalModel):
    """A bridge known only by its span (calibrated influence lines, no modes)."""

    def __init__(self, length_m: float, width_m: float = 0.0):
        self.length_m = float(length_m)
        self.width_m = float(width_m)
        self.frequencies_hz = np.zeros(0)
        self.damping_ratios = np.zeros(0)
        self.bottom_fibre_m = None

    def shapes(self, x, y, dx_order: int = 0) -> np.ndarray:
        return np.zeros((np.size(x), 0))


class LineInfluence:
    """A station's influence from calibrated lines: the line of the nearest calibrated lane.

    A wheel at lateral position y uses the line measured on the lane whose centre is closest to y;
    a line calibrated with a truck's two wheels already averages over its track.
    """

    def __init__(self, lines: Sequence[cal.InfluenceLine]):
        if not lines:
            raise CaseError("identification.model.influence_lines", "no calibrated influence line for a station")
        self.lines = sorted(lines, key=lambda ln: ln.lane_y_m)
        self.lanes = np.array([ln.lane_y_m for ln in self.lines])

    def __call__(self, x, y=None) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if y is None or len(self.lines) == 1:
            return self.lines[0](x)
        y = np.broadcast_to(np.asarray(y, dtype=float), x.shape)
        nearest = np.argmin(np.abs(y[..., None] - self.lanes), axis=-1)
        out = np.zeros(x.shape)
        for i, ln in enumerate(self.lines):
            sel = nearest == i
            out[sel] = ln(x[sel])
        return out


def lines_to_dict(lines: dict) -> dict:
    """Station → list of lines, as JSON-ready data (the calibrated model file's ``influence_lines``)."""
    return {name: [{"lane_y_m": ln.lane_y_m, "x_m": ln.x_m.tolist(), "values": ln.values.tolist(),
                    "residual_percent": ln.residual_percent} for ln in lst] for name, lst in lines.items()}


def lines_from_dict(data: dict) -> dict:
    """The inverse of :func:`lines_to_dict`; errors name the station."""
    out = {}
    for name, lst in data.items():
        lines = []
        for i, d in enumerate(lst):
            try:
                x = np.asarray(d["x_m"], dtype=float)
                v = np.asarray(d["values"], dtype=float)
                lines.append(cal.InfluenceLine(x_m=x, values=v, lane_y_m=float(d.get("lane_y_m", 0.0)),
                                               residual_percent=float(d.get("residual_percent", float("nan")))))
            except (KeyError, TypeError, ValueError) as exc:
                raise CaseError(f"influence_lines.{name}.{i}", f"needs x_m and values lists ({exc})") from None
            if x.ndim != 1 or x.size != v.size or x.size < 2 or np.any(np.diff(x) <= 0):
                raise CaseError(f"influence_lines.{name}.{i}", "x_m must increase and match values in length")
        out[name] = lines
    return out


# ------------------------------------------------------------------------------------------------
# Calibration


@dataclass(frozen=True)
class CalibrationResult:
    """What a calibration found.

    Attributes
    ----------
    stiffness_factor : float
        Bridge stiffness / the model's stiffness before calibration (applied to the model).
    mass_factor : float
        Bridge mass / the model's mass (from the frequency ratio and the stiffness factor).
    damping_ratio : float or None
        Damping ratio of the first mode from the free decay (None when no decay was recorded).
    measured_frequency_hz, model_frequency_hz : float or None
        First natural frequency in the records' free vibration, and the model's before calibration.
    residual_percent : float
        Misfit of the low-passed records by the calibrated model's static response to the known loads.
    influence_lines : dict
        Station → list of :class:`~core.field.calibration.InfluenceLine`.
    error : ModelError
        The model error after calibration (the input error combined with the factors found).
    runs : int
    """

    stiffness_factor: float
    mass_factor: float
    damping_ratio: float | None
    measured_frequency_hz: float | None
    model_frequency_hz: float | None
    residual_percent: float
    influence_lines: dict
    error: ModelError
    runs: int

    def to_dict(self) -> dict:
        return {"stiffness_factor": self.stiffness_factor, "mass_factor": self.mass_factor,
                "damping_ratio": self.damping_ratio, "measured_frequency_hz": self.measured_frequency_hz,
                "model_frequency_hz": self.model_frequency_hz, "residual_percent": self.residual_percent,
                "runs": self.runs, "model_after": dataclasses.asdict(self.error),
                "influence_line_residual_percent": {n: [ln.residual_percent for ln in lst]
                                                    for n, lst in self.influence_lines.items()}}


@dataclass(frozen=True)
class CalibrationRun:
    """One calibration crossing as a field installation has it."""

    time_s: np.ndarray
    records: np.ndarray  # (n_t, n_s) responses of the stations used
    paths: list  # AxlePath per axle
    static_loads_n: np.ndarray  # (n_axles,) the weighed loads, in the order of the paths
    exit_time_s: float  # when the last axle left the span


def calibration_runs(truth: ModalModel, vehicles: Sequence, road, stations, solver_settings,
                     settings: IdentificationSettings, kin: KinematicsSpec | None,
                     free_vibration_s: float = CALIBRATION_FREE_VIBRATION_S) -> list[CalibrationRun]:
    """Simulate each calibration vehicle alone on the true bridge and record what the sensors see.

    Noise as the case's (its seed shifted by 1000 + run, so it is not the identified run's noise),
    kinematics as the case's.
    """
    runs = []
    for i, veh in enumerate(vehicles):
        sim_settings = replace(solver_settings, free_vibration_s=max(solver_settings.free_vibration_s,
                                                                      free_vibration_s))
        res = simulate(truth, [veh], road, stations, sim_settings)
        seed = settings.noise.seed
        noise = replace(settings.noise, seed=None if seed is None else seed + 1000 + i)
        meas = measurements_from_simulation(res, replace(settings, noise=noise, accelerometers=()))
        paths, _, _ = simulated_paths([veh], res.time_s, kin)
        rec = np.stack([meas.responses[n] for n in settings.stations], axis=1)
        model = veh.linear_model()
        exit_t = max(axle_entry_exit_s(veh, o, truth.length_m)[1] for o in model.axle_offsets_m)
        runs.append(CalibrationRun(time_s=res.time_s, records=rec, paths=paths,
                                   static_loads_n=np.asarray(model.static_loads_n, dtype=float), exit_time_s=exit_t))
    return runs


def calibrate(model: ModalModel, error: ModelError, stations, settings: IdentificationSettings,
              runs: Sequence[CalibrationRun]) -> CalibrationResult:
    """Update the model from calibration runs (see the module docstring and docs/method.md).

    Parameters
    ----------
    model : ModalModel
        The identification model before calibration.
    error : ModelError
        Its error relative to the specification it was built from (the factors found are combined
        with it).
    stations : sequence of Station
        Every station of the case (the used ones are ``settings.stations``).
    settings : IdentificationSettings
        Which stations and response; the static influence of the model is used.
    runs : sequence of CalibrationRun
    """
    if not runs:
        raise CaseError("identification.model.calibration.vehicles", "at least one calibration vehicle is needed")
    by_name = {s.name: s for s in stations}
    used = [by_name[n] for n in settings.stations]
    static_settings = replace(settings, inertia="none")
    factors, resid, freqs, zetas, lines = [], [], [], [], {n: [] for n in settings.stations}
    f1_model = float(model.frequencies_hz[0]) if model.n_modes else None
    for run in runs:
        dt = float(np.mean(np.diff(run.time_s)))
        meas = Measurements(time_s=run.time_s, responses={n: run.records[:, j] for j, n in enumerate(settings.stations)})
        problem = build_problem(model, used, meas, run.paths, static_settings)
        predicted = np.einsum("tsa,a->ts", problem.H, run.static_loads_n) * problem.h_scale
        # Low-pass below the first mode: with no modes (lines only) the model gives none; 5 Hz then.
        f_cut = f1_model if f1_model else 10.0
        k, r = cal.stiffness_factor(run.records, predicted, dt, f_cut)
        factors.append(k)
        resid.append(r)
        after = run.time_s > run.exit_time_s + 0.02
        if after.sum() > 200 and f1_model:
            fv = cal.free_vibration_modes(run.records[after], dt, n_modes=1, max_frequency_hz=3.0 * f1_model)
            if fv.frequencies_hz.size:
                freqs.append(float(fv.frequencies_hz[0]))
                zetas.append(float(fv.damping_ratios[0]))
        lp = cal.lowpass(run.records, dt, 0.5 * f_cut)
        X = np.stack([p.position_x_m for p in run.paths], axis=1)
        lane = float(np.mean(run.paths[0].wheel_y_m))
        for j, n in enumerate(settings.stations):
            lines[n].append(cal.influence_line(lp[:, j], X, run.static_loads_n, model.length_m, lane_y_m=lane))
    k = float(np.mean(factors))
    m, zeta, f_meas = 1.0, None, None
    if freqs:
        f_meas = float(np.mean(freqs))
        m = cal.mass_factor(k, f_meas / f1_model)
        zeta = float(np.mean(zetas)) if 0.0 < float(np.mean(zetas)) < 0.2 else None
    # One line per lane: runs in the same lane (within 0.5 m) are averaged.
    merged = {n: _merge_lanes(lst) for n, lst in lines.items()}
    new_error = error.combined(stiffness_factor=k, mass_factor=m, damping_ratio=zeta)
    log.info("calibration: stiffness × %.4f, mass × %.4f, damping %s, residual %.2f %%", k, m, zeta, np.mean(resid))
    return CalibrationResult(stiffness_factor=k, mass_factor=m, damping_ratio=zeta, measured_frequency_hz=f_meas,
                             model_frequency_hz=f1_model, residual_percent=float(np.mean(resid)),
                             influence_lines=merged, error=new_error, runs=len(runs))


def _merge_lanes(lines: list) -> list:
    groups: list[list] = []
    for ln in sorted(lines, key=lambda ln: ln.lane_y_m):
        if groups and abs(groups[-1][0].lane_y_m - ln.lane_y_m) < 0.5:
            groups[-1].append(ln)
        else:
            groups.append([ln])
    out = []
    for g in groups:
        out.append(cal.InfluenceLine(x_m=g[0].x_m, values=np.mean([ln.values for ln in g], axis=0),
                                     lane_y_m=float(np.mean([ln.lane_y_m for ln in g])),
                                     residual_percent=float(np.mean([ln.residual_percent for ln in g]))))
    return out


# ------------------------------------------------------------------------------------------------
# A case's identification in the field-realistic setting


@dataclass(frozen=True)
class FieldIdentification:
    """An identification with its model, kinematics and calibration reported."""

    result: object  # IdentificationResult
    model_block: dict
    kinematics_block: dict
    calibration: CalibrationResult | None = None


def identify_case_simulated(truth: ModalModel, case, result, cache_dir=None) -> FieldIdentification:
    """Identify a simulated run as the case's identification block says (model, kinematics, calibration)."""
    settings = replace(case.identification, strain_formula=case.settings.strain_formula)
    spec_model: IdentificationModel | None = getattr(case, "identification_model", None)
    kin: KinematicsSpec | None = getattr(case, "kinematics", None)
    meas = measurements_from_simulation(result, settings)
    paths, estimates, _ = simulated_paths(case.vehicles, result.time_s, kin)
    kin_block = kinematics_report(case.vehicles, estimates, kin or KinematicsSpec())
    calib = None
    if spec_model is not None and spec_model.influence_lines is not None:
        ident = identify_with_lines(truth.length_m, truth.width_m, case.stations, meas, paths, settings,
                                    spec_model.influence_lines)
        model_block = {"label": model_label(spec_model), "kind": "influence_lines", "source": spec_model.source}
        return FieldIdentification(ident, model_block, kin_block)
    model = build_model(spec_model, case.bridge, cache_dir=cache_dir, truth=truth)
    error = ModelError() if spec_model is None else spec_model.error
    if spec_model is not None and spec_model.calibration is not None:
        runs = calibration_runs(truth, spec_model.calibration.vehicles, case.road, case.stations, case.settings,
                                settings, kin, spec_model.calibration.free_vibration_s)
        calib = calibrate(model, error, case.stations, settings, runs)
        model = build_model(spec_model, case.bridge, cache_dir=cache_dir, truth=truth, error=calib.error)
    if settings.inertia == "full" and model is not truth:
        meas = whole_bridge_motion_in_model(truth, model, meas)
    ident = identify(model, case.stations, meas, paths, settings)
    model_block = {"label": model_label(spec_model, calibrated=calib is not None),
                   "simulating_model": spec_model is None or spec_model.is_simulating_model,
                   "frequencies_hz": np.asarray(model.frequencies_hz[:5], dtype=float).tolist()}
    if spec_model is not None and not spec_model.is_simulating_model:
        model_block["error"] = dataclasses.asdict(error)
        model_block["source"] = spec_model.source
    if calib is not None:
        model_block["calibration"] = calib.to_dict()
    return FieldIdentification(ident, model_block, kin_block, calib)


def with_report(fid: FieldIdentification):
    """The identification result carrying its model and kinematics blocks (for the result JSON)."""
    extra = dict(fid.result.extra)
    extra.update(model=fid.model_block, kinematics=fid.kinematics_block)
    return replace(fid.result, extra=extra)


def whole_bridge_motion_in_model(truth: ModalModel, model: ModalModel, meas: Measurements) -> Measurements:
    """The simulation's whole-bridge motion ("full" inertia) expressed in another model's modes.

    The deck's acceleration (and velocity) field on a 41 × 21 grid, least-squares fitted by the
    model's mode shapes: what "measuring the whole bridge" gives a model that is not the truth.
    """
    xg = np.linspace(0.0, truth.length_m, 41)
    yg = np.linspace(0.0, truth.width_m, 21) if truth.width_m > 0 else np.zeros(1)
    X, Y = np.meshgrid(xg, yg)
    phi_t = truth.shapes(X.ravel(), Y.ravel())
    phi_m = model.shapes(X.ravel(), Y.ravel())
    T = np.linalg.lstsq(phi_m, phi_t, rcond=None)[0]  # (n_model, n_truth)

    def convert(q):
        return None if q is None else np.asarray(q) @ T.T

    return replace(meas, modal_acceleration=convert(meas.modal_acceleration),
                   modal_velocity=convert(meas.modal_velocity))


def identify_with_lines(length_m: float, width_m: float, stations, meas, paths, settings: IdentificationSettings,
                        lines: dict):
    """Identify through calibrated influence lines alone (no modes: no inertia term)."""
    if settings.inertia != "none":
        raise CaseError("identification.inertia", "calibrated influence lines carry no modes: use inertia 'none' "
                        "(the lines are static; the bridge's vibration stays in the records)")
    missing = [n for n in settings.stations if n not in lines]
    if missing:
        raise CaseError("identification.stations", f"the influence-line file has no line for {missing}")
    surfaces = [LineInfluence(lines[n]) for n in settings.stations]
    return identify(SpanOnly(length_m, width_m), stations, meas, paths, settings, surfaces=surfaces)


def calibrate_case(case, records=None, cache_dir=None) -> CalibrationResult:
    """Calibrate a case's identification model with its vehicles as the weighed trucks.

    Without ``records`` each of the case's vehicles crosses the case's (true) bridge alone, with the
    case's road, stations, kinematics and noise (:func:`calibration_runs`); with ``records``
    (:class:`core.cases.measurements.Records` of one crossing by the case's vehicles) those are used, the
    axle paths from the records' detector hits when the kinematics are "detectors", else from the
    case's vehicles.
    """
    if case.identification is None:
        raise CaseError("identification", "calibration needs an 'identification' block (stations, response)")
    settings = replace(case.identification, strain_formula=case.settings.strain_formula)
    spec_model = case.identification_model
    if spec_model is not None and spec_model.influence_lines is not None:
        raise CaseError("identification.model.use", "calibrate a model, not influence lines")
    error = ModelError() if spec_model is None else spec_model.error
    model = build_model(spec_model, case.bridge, cache_dir=cache_dir, error=error)
    kin = case.kinematics
    if records is None:
        truth = modal_model(case.bridge, cache_dir=cache_dir)
        runs = calibration_runs(truth, case.vehicles, case.road, case.stations, case.settings, settings, kin,
                                CALIBRATION_FREE_VIBRATION_S)
    else:
        runs = [run_from_records(model, case.vehicles, records, settings, kin)]
    return calibrate(model, error, case.stations, settings, runs)


def run_from_records(model: ModalModel, vehicles, records, settings: IdentificationSettings,
                     kin: KinematicsSpec | None) -> CalibrationRun:
    """A measured calibration crossing (records of the case's vehicles, whose static loads are known)."""
    meas = records.measurements(replace(settings, accelerometers=()))
    rec = np.stack([np.asarray(meas.responses[n], dtype=float) for n in settings.stations], axis=1)
    if kin is not None and kin.source == "detectors":
        hits = getattr(records, "hits", None)
        if not hits:
            raise CaseError("identification.kinematics", "detector kinematics need detector hits in the records "
                            "(# hit lines, docs/measurements-format.md)")
        paths, _ = detector_paths(vehicles, records.time_s, hits)
    else:
        paths = axle_paths(vehicles, records.time_s)
    loads = np.concatenate([np.asarray(v.linear_model().static_loads_n, dtype=float) for v in vehicles])
    exit_t = max(axle_entry_exit_s(v, o, model.length_m)[1] for v in vehicles for o in v.linear_model().axle_offsets_m)
    return CalibrationRun(time_s=records.time_s, records=rec, paths=paths, static_loads_n=loads, exit_time_s=exit_t)
