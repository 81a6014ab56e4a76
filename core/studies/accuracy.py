"""A COST 323 accuracy study over simulated traffic, in a stated field-realistic setting.

The study simulates a population of trucks (:mod:`core.vehicles.traffic`) crossing the **true** bridge one at a
time, identifies each from what an installation records (noisy station records, a few
accelerometers, axle-detector kinematics) through the **identification model** (not the truth,
calibrated once with a documented truck of known weight), and reports the accuracy the way B-WIM
does: the COST 323 class (:mod:`core.field.cost323`) for gross vehicle weight, groups of axles, single
axles and axles of a group, the time-varying axle-force error, and the same for conventional B-WIM
(Moses, no inertia term) on the same records.

Static weights of the best method: its own static stage, i.e. constant loads fitted to the records
net of the bridge's inertia and damping response (estimated from the accelerometers), which anchor
its dynamic loads. The mean of its identified dynamic force over the inner span is reported too
(``best_dynamic_mean`` per truck): on population seed 7 (25 trucks, not a reported seed) it gave a
gross-weight spread of 2.6 % against 1.4 % for the static stage, hence the choice. Moses gives one
constant load per axle with no inertia term (conventional B-WIM).
"""
from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ..bridge.cache import modal_model
from ..bridge.perturb import ModelError, perturbed_spec
from ..errors import CaseError
from ..field import cost323
from ..field.model import (CalibrationSpec, IdentificationModel, KinematicsSpec, build_model, calibrate,
    calibration_runs, model_label, simulated_paths, whole_bridge_motion_in_model)
from ..field.updating import update_support
from ..identification import IdentificationSettings, identify, measurements_from_simulation
from ..identification.layout import check_stations_for_axles
from ..identification.problem import check_settings
from ..simulation.metrics import error_percent
from ..simulation.solver import SolverSettings, simulate
from ..vehicles.roughness import RoughnessSpec
from ..vehicles.traffic import LANES_Y_M, draw_trucks
from . import field_setting as fs
from .field_setting import AbsoluteNoise
from .intervals import band_samples, band_uncertainty, coverage_summary, static_intervals, truck_coverage
from .skill import skill_summary, truck_skill
from .study_report import study_csv, study_markdown  # noqa: F401 - the study's public names

log = logging.getLogger(__name__)

STUDY_SCHEMA = "axleload.accuracy/1"


@dataclass(frozen=True)
class StudySetting:
    """Everything a study keeps fixed (the bridge, the installation, the model, the road class).

    Attributes
    ----------
    bridge : bridge spec
        The true bridge (simulated).
    stations : tuple of Station
    settings : IdentificationSettings
        Stations, response, method (the best: "crossing"), inertia, accelerometers, noise.
    model : IdentificationModel or None
        The identification model (error and calibration runs); None: the simulating model.
    kinematics : KinematicsSpec or None
    roughness_m3 : float
        Road roughness coefficient Φ(n0) of every truck's road (m³/cycle); each truck has its own seed.
    solver : SolverSettings
    description : str
        The setting in words.
    test_conditions, environment : str
        COST 323 conditions of the sample (default R2, I: a sample of the traffic flow, one bridge state).
    lateral : {"lane_centre", "estimated", "true"}
        The lateral position the identification's axle paths carry (:mod:`core.studies.field_setting`):
        the lane's centre (default), the estimate from a line of strain gauges across the span, or the
        truck's true position (the idealised problem only).
    sensor_noise : AbsoluteNoise or None
        Noise in absolute units with offsets and drift (then ``settings.noise`` must be zero); None: the
        relative noise of ``settings.noise``.
    update_support : bool
        Before the calibration, update the model's supports' rotational stiffness to the calibration runs
        (:func:`core.field.updating.update_support`: a calibration that corrects shape).
    model_uncertainty : float
        Relative standard uncertainty of the model's scale beyond the calibration's: the intervals and
        bands use it and the calibration's fit residual in quadrature
        (:func:`~core.studies.intervals.band_uncertainty`, :mod:`core.studies.intervals`).
    """

    bridge: object
    stations: tuple
    settings: IdentificationSettings
    model: IdentificationModel | None
    kinematics: KinematicsSpec | None
    roughness_m3: float
    solver: SolverSettings = SolverSettings()
    description: str = ""
    test_conditions: str = "R2"
    environment: str = "I"
    lateral: str = "lane_centre"
    sensor_noise: AbsoluteNoise | None = None
    update_support: bool = False
    model_uncertainty: float = 0.0


def _static_from_dynamic(force: np.ndarray, x: np.ndarray, length_m: float, trim: float) -> float:
    inner = (x >= trim * length_m) & (x <= (1.0 - trim) * length_m) & np.isfinite(force)
    if not inner.any():
        inner = np.isfinite(force)
    return float(np.mean(force[inner]))


def _truck_errors(truck, res, ident, static_n: np.ndarray, length_m: float) -> dict:
    loads = np.asarray(truck.axle_loads_n, dtype=float)
    err = 100.0 * (static_n - loads) / loads
    groups = [list(g) for g in truck.groups]
    single = [g[0] for g in groups if len(g) == 1]
    grouped = [g for g in groups if len(g) > 1]
    dyn = [error_percent(ident.axles[a].identified_force_n, ax.true_force_n,
                         (ax.position_x_m > 0) & (ax.position_x_m < length_m)) for a, ax in enumerate(res.axles)]
    return {
        "gross_percent": float(100.0 * (static_n.sum() - loads.sum()) / loads.sum()),
        "single_axle_percent": [float(err[a]) for a in single],
        "group_percent": [float(100.0 * (static_n[g].sum() - loads[g].sum()) / loads[g].sum()) for g in grouped],
        "axle_of_group_percent": [float(err[a]) for g in grouped for a in g],
        "axle_percent": err.tolist(),
        "dynamic_percent": [float(d) for d in dyn],
        "dynamic_skill": truck_skill(truck, res, ident, length_m),
    }


def _classify(rows: list[dict], key: str, test_conditions: str, environment: str) -> dict:
    """Each criterion's COST 323 result (``CriterionResult.to_dict()``), the system's ``overall`` class and,
    when that is undecided, ``overall_not_classified``: the criteria too thinly weighed, with their n."""
    out, results = {}, []
    names = {"gross_vehicle_weight": "gross_percent", "group_of_axles": "group_percent",
             "single_axle": "single_axle_percent", "axle_of_group": "axle_of_group_percent"}
    for criterion, field_name in names.items():
        values = []
        for r in rows:
            v = r[key][field_name]
            values += v if isinstance(v, list) else [v]
        result = cost323.classify(values, criterion, test_conditions, environment)
        results.append(result)
        out[criterion] = result.to_dict()
    out["overall"] = cost323.overall_class(results)
    thin = [f"{r.criterion.replace('_', ' ')} ({r.reason})" for r in results if r.n > 0 and not r.classified]
    out["overall_not_classified"] = "too few weighings in " + ", ".join(thin) if thin else None
    return out


def _dynamic_summary(rows: list[dict], key: str) -> dict:
    d = np.array([x for r in rows for x in r[key]["dynamic_percent"] if np.isfinite(x)])
    if d.size == 0:
        return {"mean": None, "median": None, "p95": None, "n": 0}
    return {"mean": float(d.mean()), "median": float(np.median(d)), "p95": float(np.percentile(d, 95)),
            "n": int(d.size)}


@dataclass(frozen=True)
class StudyPreparation:
    """What every truck of a study shares once the model is calibrated (:func:`prepare_study`): picklable,
    so that chunks of trucks can run on other processes (:func:`study_rows`).

    Attributes
    ----------
    spec_model : IdentificationModel or None
        The identification model as the trucks use it (its supports updated, when the setting says so).
    calibration : CalibrationResult or None
    support : the support update's result, or None
    gauges : tuple of Station
        The gauge line of the lateral estimate (empty unless ``lateral`` is ``"estimated"``).
    """

    spec_model: IdentificationModel | None
    calibration: object | None
    support: object | None
    gauges: tuple

    @property
    def model_error(self):
        """The error :func:`~core.field.model.build_model` applies (the calibrated one; None: the spec's)."""
        return None if self.calibration is None else self.calibration.error


def study_trucks(n_trucks: int, seed: int = 0, indices=None) -> list:
    """The study's trucks (:func:`~core.vehicles.traffic.draw_trucks`), or only those of ``indices``.

    Truck ``i`` is the ``i``-th draw of the population's generator: the same whatever ``n_trucks``, so
    a chunk of trucks draws only as far as its last one.
    """
    if indices is None:
        return draw_trucks(n_trucks, seed=seed)
    indices = [int(i) for i in indices]
    if any(not 0 <= i < n_trucks for i in indices):
        raise CaseError("trucks", f"truck indices must be within 0..{n_trucks - 1}")
    drawn = draw_trucks(max(indices) + 1, seed=seed) if indices else []
    return [drawn[i] for i in indices]


def check_study(setting: StudySetting, n_trucks: int, seed: int = 0, cache_dir=None,
                length_m: float | None = None) -> None:
    """Refuse a study whose layout cannot work before any truck is simulated: a method that solves each
    instant with fewer stations than some truck puts axles on the span at once
    (:func:`~core.identification.layout.check_stations_for_axles`, each truck alone). ``length_m``: the
    bridge's span, if known without its modes (else they are built or read from the cache)."""
    if length_m is None:
        length_m = modal_model(setting.bridge, cache_dir=cache_dir).length_m
    trucks = study_trucks(n_trucks, seed)
    check_stations_for_axles(setting.settings, [t.core_vehicle() for t in trucks], length_m, alone=True)


def prepare_study(setting: StudySetting, seed: int = 0, cache_dir=None) -> StudyPreparation:
    """The study's model, calibrated once for every truck (the first part of :func:`run_study`)."""
    truth = modal_model(setting.bridge, cache_dir=cache_dir)
    settings = setting.settings
    gauges = fs.check_lateral(setting.lateral, setting.stations, truth.bottom_fibre_m is not None)
    noise_abs = setting.sensor_noise
    if noise_abs is not None and settings.noise.level != 0.0:
        raise CaseError("identification.noise", "give either relative noise or absolute sensor noise, not both")
    spec_model = setting.model
    calib = support = None
    if spec_model is not None and spec_model.calibration is not None:
        model = build_model(spec_model, setting.bridge, cache_dir=cache_dir, truth=truth)
        road = RoughnessSpec(phi0_m3=setting.roughness_m3, seed=seed + 10_000)
        runs = calibration_runs(truth, spec_model.calibration.vehicles, road, setting.stations, setting.solver,
                                settings, setting.kinematics, spec_model.calibration.free_vibration_s)
        if noise_abs is not None:
            runs = fs.noisy_calibration_runs(runs, settings.response, noise_abs)
        if setting.update_support:
            base = perturbed_spec(spec_model.bridge or setting.bridge, spec_model.error)
            support = update_support(base, setting.stations, settings, runs, cache_dir=cache_dir)
            spec_model = replace(spec_model, bridge=support.spec, error=ModelError())
            model = build_model(spec_model, setting.bridge, cache_dir=cache_dir, truth=truth)
        calib = calibrate(model, spec_model.error, setting.stations, settings, runs)
    return StudyPreparation(spec_model=spec_model, calibration=calib, support=support, gauges=tuple(gauges))


def study_rows(setting: StudySetting, prepared: StudyPreparation, n_trucks: int, seed: int = 0, indices=None,
               cache_dir=None, progress: Callable[[float], None] | None = None) -> list[dict]:
    """The rows of trucks ``indices`` (default: all) of a study: each truck simulated, identified by
    both methods and scored.

    A truck's row is a function of the setting, the preparation and its index alone (its draw, its
    road's seed, its noise and detector seeds shifted by its index), so the trucks may be split into
    chunks run anywhere and in any order: their rows are those of the whole run.
    """
    truth = modal_model(setting.bridge, cache_dir=cache_dir)
    model = build_model(prepared.spec_model, setting.bridge, cache_dir=cache_dir, truth=truth,
                        error=prepared.model_error)
    settings, noise_abs, gauges = setting.settings, setting.sensor_noise, prepared.gauges
    moses_settings = replace(settings, method="moses", inertia="none", accelerometers=())
    indices = range(n_trucks) if indices is None else indices
    trucks = study_trucks(n_trucks, seed, indices)
    rows = []
    for done, truck in enumerate(trucks, start=1):
        i = truck.index
        veh = truck.core_vehicle()
        res = simulate(truth, [veh], RoughnessSpec(phi0_m3=setting.roughness_m3, seed=truck.road_seed),
                       setting.stations, setting.solver)
        noise_seed = None if settings.noise.seed is None else settings.noise.seed + 1 + i
        s_i = replace(settings, noise=replace(settings.noise, seed=noise_seed),
                      strain_formula=setting.solver.strain_formula)
        kin = setting.kinematics
        if kin is not None and kin.detectors is not None and kin.detectors.seed is not None:
            kin = replace(kin, detectors=replace(kin.detectors, seed=kin.detectors.seed + i))
        paths, estimates, _ = simulated_paths([veh], res.time_s, kin)
        gauge_records = None
        if noise_abs is None:
            meas = measurements_from_simulation(res, s_i)
            if gauges:
                gauge_records = np.stack([res.stations[g.name].strain for g in gauges], axis=1)
        else:
            meas, gauge_records = fs.noisy_measurements(res, s_i, noise_abs, None if noise_abs.seed is None
                                                        else noise_abs.seed + 1 + i, paths,
                                                        tuple(g.name for g in gauges))
        if setting.lateral == "lane_centre":
            y_used = float(LANES_Y_M[truck.lane])
        elif setting.lateral == "estimated":
            y_used = fs.estimate_lateral(model, gauges, gauge_records, res.time_s, paths, truck.lane)
        else:
            y_used = float(truck.lateral_position_m)
        paths = fs.with_lateral(paths, y_used)
        if settings.inertia == "full" and model is not truth:
            meas = whole_bridge_motion_in_model(truth, model, meas)
        best = identify(model, setting.stations, meas, paths, s_i)
        moses = identify(model, setting.stations, meas, paths, replace(moses_settings, noise=s_i.noise,
                                                                        strain_formula=s_i.strain_formula))
        L = truth.length_m
        static_best = np.array([_static_from_dynamic(best.axles[a].identified_force_n, ax.position_x_m, L,
                                                     settings.trim_fraction) for a, ax in enumerate(res.axles)])
        static_moses = np.array([a.static_weight_n for a in moses.axles])
        static_stage = np.array([a.static_weight_n for a in best.axles])
        u = band_uncertainty(prepared.calibration, setting.model_uncertainty)
        intervals = static_intervals(model, setting.stations, meas, paths, s_i, best, static_stage, truck.groups, u)
        row = {"truck": truck.to_dict(), "best": _truck_errors(truck, res, best, static_stage, L),
               "best_dynamic_mean": _truck_errors(truck, res, best, static_best, L),
               "moses": _truck_errors(truck, res, moses, static_moses, L),
               "residual_percent": best.residual.relative_percent, "warnings": list(best.warnings),
               "lateral": {"true_m": float(truck.lateral_position_m), "used_m": y_used,
                           "error_m": y_used - float(truck.lateral_position_m)},
               "intervals_n": intervals,
               "coverage": truck_coverage(truck, intervals, band_samples(res, best, L, u))}
        if estimates is not None:
            row["speed_error_percent"] = 100.0 * (estimates[0].speed_m_s - veh.speed_at(estimates[0].t_ref_s)) \
                / veh.speed_at(estimates[0].t_ref_s)
        rows.append(row)
        if progress is not None:
            progress(done / len(trucks))
    return rows


def run_study(setting: StudySetting, n_trucks: int, seed: int = 0, progress: Callable[[float], None] | None = None,
              cache_dir=None) -> dict:
    """Run the accuracy study; returns the ``accuracy.json`` dictionary (schema ``axleload.accuracy/1``).

    Parameters
    ----------
    setting : StudySetting
    n_trucks : int
        Trucks drawn from the population (seeded by ``seed``).
    seed : int
        Seed of the population (trucks, roads); the noise and detector jitter of truck ``i`` use
        the setting's seeds shifted by ``i``.

    Before any simulation the layout is checked against the trucks drawn (:func:`check_study`). The
    study is :func:`prepare_study`, :func:`study_rows` and :func:`summarise_study` in a row; the same
    three split the trucks over processes (``app.jobs.study``).
    """
    check_study(setting, n_trucks, seed, cache_dir)
    prepared = prepare_study(setting, seed, cache_dir)
    rows = study_rows(setting, prepared, n_trucks, seed, cache_dir=cache_dir, progress=progress)
    return summarise_study(setting, prepared, n_trucks, seed, rows)


def summarise_study(setting: StudySetting, prepared: StudyPreparation, n_trucks: int, seed: int,
                    rows: list[dict]) -> dict:
    """The ``accuracy.json`` dictionary of a study's rows (in truck order): COST 323 classes of both
    methods, the dynamic error and skill, coverage, histograms. Given the rows of the trucks finished so
    far it is the study's partial result (``setting.trucks`` still says how many were asked for)."""
    settings, noise_abs, spec_model, calib = setting.settings, setting.sensor_noise, prepared.spec_model, \
        prepared.calibration
    out = {
        "schema": STUDY_SCHEMA,
        "setting": {"description": setting.description, "model": model_label(spec_model, calibrated=calib is not None),
                    "kinematics": "exact" if setting.kinematics is None or setting.kinematics.source == "exact"
                    else dataclasses.asdict(setting.kinematics.detectors),
                    "stations": list(settings.stations), "accelerometers": list(settings.accelerometers),
                    "inertia": settings.inertia, "method": settings.method,
                    "noise": ({"level": settings.noise.level, "model": settings.noise.model} if noise_abs is None
                              else {"model": "absolute", **noise_abs.to_dict()}),
                    "lateral": setting.lateral, "lateral_stations": [g.name for g in prepared.gauges],
                    "roughness_m3": setting.roughness_m3, "trucks": n_trucks, "seed": seed,
                    "test_conditions": setting.test_conditions, "environment": setting.environment,
                    "moses": "conventional B-WIM: constant axle loads by least squares, no inertia term, same records "
                             "and model"},
        "cost323": _classify(rows, "best", setting.test_conditions, setting.environment),
        "dynamic_error_percent": _dynamic_summary(rows, "best"),
        "dynamic_skill": skill_summary(rows, "best"),
        "lateral_error_m": fs.lateral_summary(rows),
        "coverage": coverage_summary(rows, band_uncertainty(calib, setting.model_uncertainty)),
        "moses": {"cost323": _classify(rows, "moses", setting.test_conditions, setting.environment),
                  "dynamic_error_percent": _dynamic_summary(rows, "moses")},
        "calibration": None if calib is None else {**calib.to_dict(),
                                                   "support_update": None if prepared.support is None
                                                                     else prepared.support.to_dict()},
        "warnings_count": sum(1 for r in rows if r["warnings"]),
        "trucks": rows,
    }
    # Error histograms for a dashboard: gross weight and single axles, both methods, on common bins.
    out["histograms"] = {name: {key: error_histogram(out, key, field_name, edges) for key in ("best", "moses")}
                         for name, field_name, edges in (
                             ("gross_percent", "gross_percent", np.linspace(-10.0, 10.0, 21)),
                             ("single_axle_percent", "single_axle_percent", np.linspace(-30.0, 30.0, 31)))}
    return out


def error_histogram(study: dict, key: str = "best", field_name: str = "gross_percent", bins=20) -> dict:
    """Histogram of one error (%) over the trucks: bin ``edges``, ``counts``, and how many fell outside."""
    values = []
    for r in study["trucks"]:
        v = r[key][field_name]
        values += v if isinstance(v, list) else [v]
    values = np.asarray(values, dtype=float)
    counts, edges = np.histogram(values, bins=bins)
    return {"edges": edges.tolist(), "counts": counts.tolist(), "outside": int(values.size - counts.sum())}


def default_setting(bridge, stations, roughness_m3: float, noise_level: float = 0.02,
                    calibration_vehicle=None, realistic: bool = True, lateral: str = "lane_centre") -> StudySetting:
    """The study's default: the realistic setting of docs/accuracy.md on the given bridge and stations."""
    from ..field.detectors import DetectorSpec
    from ..identification import NoiseSpec

    names = tuple(s.name for s in stations)
    settings = IdentificationSettings(stations=names, method="crossing", inertia="sensors",
                                      accelerometers=names[:3], noise=NoiseSpec(level=noise_level, seed=1))
    model = None
    if realistic:
        calib = None if calibration_vehicle is None else CalibrationSpec(vehicles=(calibration_vehicle,))
        model = IdentificationModel(error=REALISTIC_ERROR, calibration=calib)
    kin = KinematicsSpec(source="detectors", detectors=DetectorSpec(positions_m=DETECTORS_M, resolution_s=0.001))
    return StudySetting(bridge=bridge, stations=tuple(stations), settings=settings, model=model, kinematics=kin,
                        roughness_m3=roughness_m3, description=REALISTIC_DESCRIPTION if realistic else
                        "simulating model, detector kinematics", lateral=lateral)


#: The realistic setting's model error (docs/accuracy.md): the model's E is 0.95 of the bridge's, its
#: density 1.03 of it, damping 2 % assumed (the bridge has 3 %), a 24×16 mesh for 48×32, 10 modes for 20.
REALISTIC_ERROR = ModelError(stiffness_factor=0.95, mass_factor=1.03, damping_ratio=0.02, n_modes=10, mesh=(24, 16))
#: Axle detectors of the realistic setting (m): two on the approach and one on the deck.
DETECTORS_M = (-7.0, -3.5, 1.0)
REALISTIC_DESCRIPTION = ("true bridge: the baseline slab with 3 % damping; model: E × 0.95, density × 1.03, "
                         "damping 2 %, mesh 24×16, 10 modes; axle detectors at x = -7, -3.5, 1 m with 1 ms "
                         "resolution; three accelerometers (S1, S2, S4); 2 % noise")


def calibration_truck(speed_m_s: float = 5.0, lateral_position_m: float = 2.0):
    """The documented calibration truck: the default 3-axle truck (steer + tandem, 4.2 m and 1.3 m, about
    22.9 t), 1.8 m track, at a crawl (5 m/s) in the slow lane, starting 10 m before the bridge."""
    from ..vehicles.vehicle import DEFAULT_TRUCK, RigidBodyVehicle

    return RigidBodyVehicle(speed_m_s=speed_m_s, lateral_position_m=lateral_position_m, start_position_m=-10.0,
                            track_m=1.8, **DEFAULT_TRUCK)


def baseline_setting(noise_level: float = 0.02, realistic: bool = True, calibrated: bool = True,
                     lateral: str = "lane_centre") -> StudySetting:
    """The study's default: the baseline preset's slab (3 % damping: the truth) and its four stations,
    average road, in the realistic setting, calibrated with one crawl run of the calibration truck;
    lateral positions from the lanes' centres unless ``lateral`` says otherwise."""
    from ..cases import presets
    from ..responses.stations import Station
    from ..vehicles.roughness import roughness_coefficient

    truth = dataclasses.replace(presets.paper_slab(), damping_ratio=0.03)
    stations = tuple(Station(n, x, y) for n, (x, y) in presets.STATIONS.items())
    return default_setting(truth, stations, roughness_coefficient("average"), noise_level=noise_level,
                           calibration_vehicle=calibration_truck() if calibrated else None, realistic=realistic,
                           lateral=lateral)


#: Realistic setting 2 ("field"): the true slab's edges at x = 0 and L are partly fixed by rotational
#: springs of 5.371e7 N·m/rad per metre of edge: κ = k_r L / D = 4/3 with D = E h³ / (12 (1 − ν²)) of the
#: slab, the beam formula's 20 % (:func:`~core.bridge.fe_beam.rotational_stiffness_for_moment_reduction`);
#: on the plate they take 18.5 % off the mid-span strain at (6, 4) under an axle centred there
#: (16.9 % in the slow lane) and 29 % off its deflection (docs/accuracy.md).
FIELD_MOMENT_REDUCTION = 0.20
#: ... and a softened zone (cracked concrete): D × 0.7 for 7 m ≤ x ≤ 9 m.
FIELD_SOFTENED_ZONE = (7.0, 9.0, 0.7)
#: The field setting's gauge line across mid-span (strain gauges, used for the lateral estimate only):
#: with S2 (y = 2) and S5 (y = 4) seven gauges at x = 6 m, y = 1..7 m.
#: The field setting's vehicle-dynamics prior on the time-varying loads (a share of the mean static axle
#: weight, IdentificationSettings.load_prior). Tuned on population seeds 7 and 8 (50 trucks each, shape
#: calibration), never on the reported seed 1. Single axles' mean skill, seed 7, lane centre / gauge-line
#: estimate: weak default prior -0.76 / 0.16; 0.1: 0.45 / 0.45; 0.2: 0.47 / 0.49; 0.3: 0.45 / 0.49;
#: 0.4: 0.42 / 0.48; 0.6: 0.36 / 0.47; 1.0: 0.24 / 0.43 (seed 8, estimate: 0.08, 0.42, 0.45, 0.46, 0.45,
#: 0.44). A tighter prior narrows the forces' bands below their spread: their samples' coverage, seed 7,
#: lane centre, was 0.77 at 0.1, 0.87 at 0.2, 0.92 at 0.3, 0.94 at 0.4; 0.3 keeps it above 90 %.
FIELD_LOAD_PRIOR = 0.3
FIELD_GAUGES = {"G1": (6.0, 1.0), "G3": (6.0, 3.0), "G5": (6.0, 5.0), "G6": (6.0, 6.0), "G7": (6.0, 7.0)}


def field_setting(lateral: str = "lane_centre", calibrated: bool = True, sensor_noise: AbsoluteNoise | None = None,
                  load_prior: float | None = FIELD_LOAD_PRIOR) -> StudySetting:
    """Realistic setting 2 ("field", docs/accuracy.md): a true slab whose supports are partly fixed and
    whose stiffness drops in a zone, identified through the nominal pinned slab (coarser, fewer modes),
    lateral positions never the truth, absolute sensor noise with offsets and drift. ``load_prior``: the
    whole-crossing method's vehicle-dynamics prior (:attr:`IdentificationSettings.load_prior`; None: the
    weak default prior)."""
    from ..bridge.fe_beam import rotational_stiffness_for_moment_reduction
    from ..bridge.restraint import SoftenedZone
    from ..cases import presets
    from ..field.detectors import DetectorSpec
    from ..identification import NoiseSpec
    from ..responses.stations import Station
    from ..vehicles.roughness import roughness_coefficient

    if lateral == "true":
        raise CaseError("lateral", "the field setting never hands the identification the true lateral position: "
                        "use 'lane_centre' or 'estimated'")
    nominal = presets.paper_slab()
    d = nominal.elastic_modulus_pa * nominal.thickness_m ** 3 / (12.0 * (1.0 - nominal.poisson_ratio ** 2))
    k_r = rotational_stiffness_for_moment_reduction(FIELD_MOMENT_REDUCTION, d, nominal.length_m)
    truth = dataclasses.replace(nominal, damping_ratio=0.03, support_rotational_stiffness=k_r,
                                softened_zone=SoftenedZone(*FIELD_SOFTENED_ZONE))
    model_spec = dataclasses.replace(presets.paper_slab(n_modes=10, nx=24, ny=16), damping_ratio=0.02)
    stations = tuple(Station(n, x, y) for n, (x, y) in {**presets.STATIONS, **FIELD_GAUGES}.items())
    names = tuple(presets.STATIONS)
    settings = IdentificationSettings(stations=names, method="crossing", inertia="sensors",
                                      accelerometers=names[:3], noise=NoiseSpec(level=0.0, seed=1),
                                      load_prior=load_prior)
    check_settings(settings)  # a load_prior out of range: a CaseError naming identification.load_prior
    calib = CalibrationSpec(vehicles=(calibration_truck(),)) if calibrated else None
    model = IdentificationModel(bridge=model_spec, calibration=calib, source="the nominal pinned slab")
    kin = KinematicsSpec(source="detectors", detectors=DetectorSpec(positions_m=DETECTORS_M, resolution_s=0.001))
    noise = sensor_noise or AbsoluteNoise()
    zone = FIELD_SOFTENED_ZONE
    description = (f"true bridge: the baseline slab with 3 % damping, edges partly fixed (k_r = {k_r:.4g} N·m/rad per "
                   f"m, the beam formula's {100 * FIELD_MOMENT_REDUCTION:g} % off the mid-span moment), D × {zone[2]:g} "
                   f"for {zone[0]:g} ≤ x ≤ {zone[1]:g} m; model: the nominal pinned slab, damping 2 %, mesh 24×16, "
                   f"10 modes; axle detectors at x = -7, -3.5, 1 m with 1 ms resolution; three accelerometers "
                   f"(S1, S2, S4); {noise.describe()}; lateral position: {lateral.replace('_', ' ')}; "
                   + ("whole-crossing loads with the weak prior" if load_prior is None else
                      f"whole-crossing loads with a vehicle-dynamics prior of {load_prior:g} × the mean static axle weight"))
    return StudySetting(bridge=truth, stations=stations, settings=settings, model=model, kinematics=kin,
                        roughness_m3=roughness_coefficient("average"), description=description, lateral=lateral,
                        sensor_noise=noise)


#: The study's named settings (``axleload study accuracy --setting``).
SETTINGS = ("realistic", "field", "idealised")
#: How the model is calibrated (``--calibration``): its stiffness, mass and damping factors only, or first
#: its supports' rotational stiffness by model updating (:mod:`core.field.updating`), then those factors.
CALIBRATIONS = ("scale", "supports")


def named_setting(name: str, lateral: str | None = None, calibration: str = "scale") -> StudySetting:
    """The setting ``name`` of :data:`SETTINGS` with the default lateral option (lane centre) or ``lateral``,
    calibrated as ``calibration`` (:data:`CALIBRATIONS`) says."""
    if name not in SETTINGS:
        raise CaseError("setting", f"must be one of {SETTINGS}, got {name!r}")
    if calibration not in CALIBRATIONS:
        raise CaseError("calibration", f"must be one of {CALIBRATIONS}, got {calibration!r}")
    if calibration == "supports" and name == "idealised":
        raise CaseError("calibration", "the idealised setting identifies with the simulating model: nothing to calibrate")
    lateral = lateral or "lane_centre"
    setting = field_setting(lateral=lateral) if name == "field" else baseline_setting(realistic=name == "realistic",
                                                                                      lateral=lateral)
    return replace(setting, update_support=calibration == "supports")


def setting_from_case(case) -> StudySetting:
    """A study setting from a core case: its bridge (the truth), stations, road class, identification
    settings, identification model (with its calibration runs) and kinematics; the vehicles are not used."""
    if case.identification is None:
        raise CaseError("identification", "an accuracy study needs an 'identification' block")
    road = case.road
    phi0 = getattr(road, "phi0_m3", None)
    if phi0 is None:
        raise CaseError("road", "an accuracy study draws one random road per truck: give a roughness class, "
                        "not a measured profile")
    return StudySetting(bridge=case.bridge, stations=tuple(case.stations), settings=case.identification,
                        model=case.identification_model, kinematics=case.kinematics, roughness_m3=float(phi0),
                        solver=case.settings, description="the case's setting (bridge, stations, model, kinematics)")
