"""Accuracy on traffic streams: simulate a stream, weigh it as an installation would, score it.

:func:`run_stream_study` simulates a continuous record of two-lane traffic over an installation
(:func:`core.wim.stream.simulate_stream`), weighs it (:func:`core.wim.pipeline.weigh_record`) with
axle detectors and again without them (axles from the records), matches every weighed vehicle to
the truth and reports detection, classification, kinematics and weighing accuracy
(``stream_accuracy.json``, schema ``axleload.stream_accuracy/1``; :func:`stream_markdown`).

The setting (:class:`StreamSetting`) says which truth and which model: by default the *realistic*
one of ``docs/accuracy.md``: the true bridge is the installation's slab with 3 % damping; the
identification model has E × 0.95, density × 1.03, 2 % damping, a 24 × 16 mesh and 10 modes, and
is calibrated as an installation does it, with a weighed truck's crawl runs in each lane, records
that contain only it (simulated on the true bridge with the installation's sensor noise). The
*idealised* setting identifies through the simulating model itself (an inverse crime: for
comparison only).

Matching: a true vehicle and a detection are the same when their arrival times (front axle at
x = 0) differ by less than :data:`MATCH_S`; each is matched at most once, nearest first.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ..bridge.cache import modal_model
from ..bridge.perturb import ModelError, perturbed_spec
from ..field import cost323
from ..field.model import CalibrationRun, calibrate
from ..identification import IdentificationSettings
from ..simulation.solver import SolverSettings, simulate
from ..vehicles.kinematics import axle_entry_exit_s, axle_paths
from ..wim.installation import Installation
from ..wim.pipeline import weigh_record
from ..wim.stream import SensorNoise, simulate_stream
from ..wim.temperature import TemperatureSpec
from ..wim.traffic import TrafficSpec

STREAM_SCHEMA = "axleload.stream_accuracy/1"
#: Largest difference of arrival times (s) between a true vehicle and its detection.
MATCH_S = 0.3
#: The realistic setting's model error (as the accuracy study's: docs/accuracy.md).
REALISTIC_ERROR = ModelError(stiffness_factor=0.95, mass_factor=1.03, damping_ratio=0.02, n_modes=10, mesh=(24, 16))


@dataclass(frozen=True)
class StreamSetting:
    """Which truth, which model.

    Attributes
    ----------
    truth_damping_ratio : float
        The true bridge is the installation's bridge with this damping ratio.
    model_error : ModelError
        The identification model relative to the installation's bridge (identity: the simulating model).
    calibrate : bool
        Calibrate the model with a weighed truck's runs in each lane (crawl speed, alone on the bridge).
    calibration_speed_m_s : float
    description : str
    """

    truth_damping_ratio: float = 0.03
    model_error: ModelError = REALISTIC_ERROR
    calibrate: bool = True
    calibration_speed_m_s: float = 5.0
    description: str = ("realistic: true bridge the installation's with 3 % damping; model E × 0.95, density "
                        "× 1.03, 2 % damping, mesh 24×16, 10 modes, calibrated with a weighed 3-axle truck's "
                        "crawl runs (5 m/s) in each lane")


IDEALISED_STREAM = StreamSetting(truth_damping_ratio=0.02, model_error=ModelError(), calibrate=False,
                          description="idealised: the simulating model itself (an inverse crime, for comparison)")


def records_variant(installation: Installation) -> Installation:
    """The installation without axle detectors: axles from the stations within a quarter span of x = 0
    that are neither weighing stations nor accelerometers (the entry gauges)."""
    if installation.kinematics == "records":
        return installation
    L = float(getattr(installation.bridge, "length_m", 0.0)) or max(s.x_m for s in installation.stations)
    used = set(installation.weigh_stations) | set(installation.accelerometers)
    entry = tuple(s.name for s in installation.stations if s.name not in used and s.x_m <= 0.25 * L)
    return replace(installation, kinematics="records", detector_positions_m=(), axle_stations=entry)


def _calibrated_model(truth, installation: Installation, setting: StreamSetting, noise: SensorNoise, seed: int,
                      solver: SolverSettings = SolverSettings()):
    """The identification model, calibrated (when asked) as an installation does it."""
    from ..vehicles.vehicle import DEFAULT_TRUCK, RigidBodyVehicle

    spec = installation.bridge
    err = setting.model_error
    model = modal_model(perturbed_spec(spec, err)) if not err.is_identity else truth
    if not setting.calibrate:
        return model, None
    stations = installation.stations
    names = tuple(installation.weigh_stations)
    settings = IdentificationSettings(response=installation.response, stations=names, inertia="none")
    rng = np.random.default_rng(seed + 20_000)
    rms = noise.strain_rms if installation.response == "strain" else noise.deflection_rms
    runs = []
    for lane in installation.lanes:
        veh = RigidBodyVehicle(speed_m_s=setting.calibration_speed_m_s, lateral_position_m=lane.y_m,
                               start_position_m=-10.0, track_m=1.8, **DEFAULT_TRUCK)
        res = simulate(truth, [veh], None, stations, replace(solver, free_vibration_s=1.0))
        clean = np.stack([(res.stations[n].strain if installation.response == "strain" else
                           res.stations[n].deflection_m) for n in names], axis=1)
        records = clean + rms * rng.standard_normal(clean.shape)
        lin = veh.linear_model()
        exit_t = max(axle_entry_exit_s(veh, o, truth.length_m)[1] for o in lin.axle_offsets_m)
        runs.append(CalibrationRun(time_s=res.time_s, records=records, paths=axle_paths([veh], res.time_s),
                                   static_loads_n=np.asarray(lin.static_loads_n, dtype=float), exit_time_s=exit_t))
    calib = calibrate(model, err, stations, settings, runs)
    return modal_model(perturbed_spec(spec, calib.error)), calib


def _match(true_t: np.ndarray, found_t: np.ndarray, tol: float = MATCH_S) -> list[tuple[int, int]]:
    """Pairs (true index, found index), nearest first, each index at most once."""
    if not true_t.size or not found_t.size:
        return []
    d = np.abs(true_t[:, None] - found_t[None, :])
    pairs, used_t, used_f = [], set(), set()
    for flat in np.argsort(d, axis=None):
        i, j = divmod(int(flat), found_t.size)
        if d[i, j] >= tol:
            break
        if i not in used_t and j not in used_f:
            pairs.append((i, j))
            used_t.add(i)
            used_f.add(j)
    return pairs


def _classes(errors: dict, test_conditions: str = "R2", environment: str = "I") -> dict:
    return {criterion: cost323.classify(values, criterion, test_conditions, environment).to_dict()
            for criterion, values in errors.items()}


def stream_accuracy(truth, result: dict) -> dict:
    """Score one weighing of a stream against its truth (see the module docstring)."""
    trucks = [v for v in truth.vehicles if v.kind == "truck"]
    weighed = result["vehicles"]
    t_true = np.array([v.arrival_s for v in trucks])
    t_found = np.array([v["arrival_s"] for v in weighed])
    pairs = _match(t_true, t_found)
    matched_found = {j for _, j in pairs}
    # a true truck counted as a car is detected, not weighed
    car_t = np.array([c["arrival_s"] for c in result.get("car_list", [])])
    unmatched = [i for i in range(len(trucks)) if i not in {p[0] for p in pairs}]
    as_car = _match(t_true[unmatched], car_t) if unmatched else []
    speed_err, lateral_err = [], []
    spacing_ok = axle_ok = lane_ok = 0
    errs = {"best": {"gross_vehicle_weight": [], "group_of_axles": [], "single_axle": []},
            "moses": {"gross_vehicle_weight": [], "group_of_axles": [], "single_axle": []}}
    multi = {"best": {"gross_vehicle_weight": []}, "moses": {"gross_vehicle_weight": []}}
    covered_gross, covered_axle, n_axle = 0, 0, 0
    rows = []
    for i, j in pairs:
        tv, w = trucks[i], weighed[j]
        rows.append({"arrival_s": tv.arrival_s, "lane": tv.lane, "configuration": tv.configuration,
                     "axles": len(tv.static_axle_loads_n), "axles_found": len(w["axle_loads_n"]),
                     "gross_n": float(sum(tv.static_axle_loads_n)), "gross_weighed_n": w["gross_weight_n"],
                     "gross_moses_n": w["moses_gross_weight_n"], "speed_m_s": tv.speed_m_s,
                     "speed_found_m_s": w["speed_m_s"], "lateral_m": tv.lateral_position_m,
                     "lateral_found_m": w["lateral_position_m"], "event": w["event"],
                     "gross_interval_n": list(w["gross_weight_interval_n"]), "warnings": w["warnings"]})
        lane_ok += int(w["lane"] == tv.lane)
        speed_err.append(100.0 * (w["speed_m_s"] - tv.speed_m_s) / tv.speed_m_s)
        lateral_err.append(w["lateral_position_m"] - tv.lateral_position_m)
        true_loads = np.asarray(tv.static_axle_loads_n, dtype=float)
        gross_true = float(true_loads.sum())
        lo, hi = w["gross_weight_interval_n"]
        covered_gross += int(lo <= gross_true <= hi)
        in_event = next((e for e in result["events"] if e["index"] == w["event"]), None)
        for key, gross in (("best", w["gross_weight_n"]), ("moses", w["moses_gross_weight_n"])):
            e = 100.0 * (gross - gross_true) / gross_true
            errs[key]["gross_vehicle_weight"].append(e)
            if in_event is not None and in_event["multiple_presence"]:
                multi[key]["gross_vehicle_weight"].append(e)
        if len(w["axle_loads_n"]) != true_loads.size:
            continue
        axle_ok += 1
        spacing_ok += int(np.all(np.abs(np.asarray(w["axle_spacings_m"]) - np.asarray(tv.spacings_m)) <= 0.15))
        intervals = np.asarray(w["axle_load_interval_n"])
        covered_axle += int(np.sum((intervals[:, 0] <= true_loads) & (true_loads <= intervals[:, 1])))
        n_axle += true_loads.size
        for key, loads in (("best", np.asarray(w["axle_loads_n"])), ("moses", np.asarray(w["moses_axle_loads_n"]))):
            for g in tv.groups:
                g = list(g)
                e = 100.0 * (loads[g].sum() - true_loads[g].sum()) / true_loads[g].sum()
                errs[key]["single_axle" if len(g) == 1 else "group_of_axles"].append(float(e))
    n = len(trucks)
    false = len(weighed) - len(matched_found)
    speed = np.abs(np.array(speed_err))
    return {
        "trucks": n, "detected": len(pairs) + len(as_car), "weighed_as_trucks": len(pairs),
        "counted_as_cars": len(as_car), "false_detections": false,
        "cars": sum(1 for v in truth.vehicles if v.kind == "car"), "cars_counted": int(result.get("cars", 0)),
        "axle_count_correct": axle_ok, "lane_correct": lane_ok,
        "spacing_within_0_15_m": spacing_ok,
        "speed_error_percent": {"p95": float(np.percentile(speed, 95)) if speed.size else None,
                                "mean": float(np.mean(speed_err)) if speed_err else None},
        "lateral_rms_m": float(np.sqrt(np.mean(np.square(lateral_err)))) if lateral_err else None,
        "cost323": _classes(errs["best"]), "moses": {"cost323": _classes(errs["moses"])},
        "multiple_presence": {"events": sum(1 for e in result["events"] if e["multiple_presence"]),
                              "cost323": _classes(multi["best"]), "moses": {"cost323": _classes(multi["moses"])}},
        "coverage": {"gross_weight": covered_gross / len(pairs) if pairs else None,
                     "axle": covered_axle / n_axle if n_axle else None, "n_trucks": len(pairs), "n_axles": n_axle},
        "missed": [{"arrival_s": trucks[i].arrival_s, "lane": trucks[i].lane, "axles": len(trucks[i].spacings_m) + 1}
                   for i in unmatched if i not in {unmatched[k] for k, _ in as_car}],
        "trucks_weighed": rows,
    }


def run_stream_study(installation: Installation, traffic: TrafficSpec, duration_s: float, seed: int = 1,
                     noise: SensorNoise = SensorNoise(), setting: StreamSetting = StreamSetting(),
                     kinematics: tuple[str, ...] = ("detectors", "records"),
                     progress: Callable[[float], None] | None = None,
                     temperature: TemperatureSpec | None = None, solver: SolverSettings = SolverSettings()) -> dict:
    """Simulate a stream, weigh it with and without detectors, and score both (module docstring).
    ``temperature``: the true bridge's stiffness following the deck's temperature (the calibration is at
    its reference temperature). ``solver``: the simulations' settings (a service's work limits,
    ``max_time_steps`` / ``max_work``; the default as before)."""
    truth = modal_model(dataclasses.replace(installation.bridge, damping_ratio=setting.truth_damping_ratio))
    traffic = replace(traffic, seed=seed)
    noise = replace(noise, seed=seed) if hasattr(noise, "seed") else noise
    record, stream_truth = simulate_stream(truth, installation, traffic, duration_s, noise=noise,
                                           temperature=temperature, settings=solver)
    if progress is not None:
        progress(0.3)
    model, calib = _calibrated_model(truth, installation, setting, noise, seed, solver)
    out = {"schema": STREAM_SCHEMA, "setting": {"description": setting.description, "duration_s": duration_s,
                                                "seed": seed, "traffic": dataclasses.asdict(traffic),
                                                "noise": dataclasses.asdict(noise),
                                                "temperature": stream_truth.settings["temperature"]},
           "calibration": None if calib is None else calib.to_dict()}
    for k, kin in enumerate(kinematics):
        inst = installation if kin == installation.kinematics else (
            records_variant(installation) if kin == "records" else None)
        if inst is None:
            raise ValueError(f"kinematics {kin!r}: the installation has no axle detectors")
        result = weigh_record(record, inst, model, model_label=setting.description)
        out[kin] = stream_accuracy(stream_truth, result)
        if progress is not None:
            progress(0.3 + 0.7 * (k + 1) / len(kinematics))
    return out


def _pct(x, digits: int = 1) -> str:
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{100 * x:.{digits}f} %"


def stream_markdown(study: dict) -> str:
    """The study as a markdown report."""
    lines = ["# Stream accuracy", "", f"Setting: {study['setting']['description']}.",
             f"Record: {study['setting']['duration_s']:g} s, seed {study['setting']['seed']}.", ""]
    cal = study.get("calibration")
    if cal:
        lines.append(f"Calibration: stiffness × {cal['stiffness_factor']:.4f}, mass × {cal['mass_factor']:.4f}, "
                     f"residual {cal['residual_percent']:.2f} %.")
        lines.append("")
    kins = [k for k in ("detectors", "records") if k in study]
    lines += ["| | " + " | ".join(f"{k}" for k in kins) + " |", "|---|" + "---|" * len(kins)]

    def row(label, fn):
        lines.append(f"| {label} | " + " | ".join(fn(study[k]) for k in kins) + " |")

    row("trucks", lambda s: str(s["trucks"]))
    row("detected", lambda s: f"{s['detected']} ({_pct(s['detected'] / max(s['trucks'], 1))})")
    row("false detections", lambda s: str(s["false_detections"]))
    row("axle count right", lambda s: f"{s['axle_count_correct']} ({_pct(s['axle_count_correct'] / max(s['weighed_as_trucks'], 1))})")
    row("lane right", lambda s: f"{s['lane_correct']} ({_pct(s['lane_correct'] / max(s['weighed_as_trucks'], 1))})")
    row("spacings within 0.15 m", lambda s: str(s["spacing_within_0_15_m"]))
    row("speed error p95", lambda s: "–" if s["speed_error_percent"]["p95"] is None
        else f"{s['speed_error_percent']['p95']:.2f} %")
    row("lateral RMS error", lambda s: "–" if s["lateral_rms_m"] is None else f"{s['lateral_rms_m']:.3f} m")
    for crit in ("gross_vehicle_weight", "group_of_axles", "single_axle"):
        row(f"{crit.replace('_', ' ')}: class (mean ± std, n)", lambda s, c=crit: _cls(s["cost323"][c]))
        row("… Moses", lambda s, c=crit: _cls(s["moses"]["cost323"][c]))
    row("multiple presence, gross", lambda s: _cls(s["multiple_presence"]["cost323"]["gross_vehicle_weight"]))
    row("95 % interval covers gross", lambda s: _pct(s["coverage"]["gross_weight"]))
    row("95 % interval covers axle", lambda s: _pct(s["coverage"]["axle"]))
    lines.append("")
    return "\n".join(lines)


def _cls(c: dict) -> str:
    if not c or not c.get("n"):
        return "–"
    mean = c.get("mean_percent")
    std = c.get("std_percent")
    cls = c.get("class") if c.get("classified") else "not classified"
    return f"{cls} ({mean:+.2f} ± {std:.2f} %, {c['n']})" if mean is not None and std is not None else f"{cls} ({c['n']})"
