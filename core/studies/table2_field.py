"""The paper's Table 2 in realistic setting 2 ("field", docs/accuracy.md): every preset crossing made
on a truth whose supports are partly fixed and whose stiffness drops in a zone, identified through
the nominal pinned slab.

For each preset and road/noise seed:

* **the truth** is the preset's slab with 3 % damping, its supported edges partly fixed by the field
  setting's rotational springs (the beam formula's 20 % of the mid-span moment) and D × 0.7 for
  7 m ≤ x ≤ 9 m (:data:`~core.studies.accuracy.FIELD_MOMENT_REDUCTION`,
  :data:`~core.studies.accuracy.FIELD_SOFTENED_ZONE`);
* **the model** is the nominal pinned slab, 24×16 mesh, 10 modes, 2 % damping assumed;
* axle paths from the realistic setting's three detectors, the inertia term from three
  accelerometers (S1, S2, S4) unless the preset has none; the preset's own stations, vehicles,
  road and (relative) noise, as the realistic Table 2 (``benchmarks/field_accuracy.py``);
* the calibration run is recorded at every station of the case (S1, S2, S4, S5), whatever stations
  the preset identifies with: one response history cannot tell an end restraint from a softer part
  of the span (on the baseline, S5 alone, seed 6, the search put a segment at 8–12 m);
* the model is used **before calibration**, **after the scale calibration** (stiffness, mass,
  damping factors from one crawl run, 5 m/s, of the case's first vehicle) and **after the shape
  calibration** (:func:`core.field.updating.update_support`: the supports' rotational stiffness and
  a stiffness segment, then those factors), with the best method; the last also with the paper's.

The error is eq. 28 over the whole crossing, deflection, the mean over the seeds. ``axleload
reproduce table2 --setting field``.
"""
from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence

import numpy as np

from ..bridge.cache import modal_model
from ..bridge.perturb import ModelError
from ..bridge.restraint import SoftenedZone
from ..cases import presets
from ..field.detectors import DetectorSpec
from ..field.model import (
    IdentificationModel,
    KinematicsSpec,
    build_model,
    calibrate,
    calibration_runs,
    simulated_paths,
)
from ..field.updating import flexural_rigidity, update_support
from ..identification import identify, measurements_from_simulation
from ..simulation.metrics import axle_errors, dynamic_skill
from ..simulation.solver import simulate
from ..vehicles.kinematics import on_span

#: Road/noise seeds of the realistic Table 2 (benchmarks/field_accuracy.py), so the rows sit side by side.
FIELD_SEEDS = (6, 7, 8, 9, 10)
ACCELEROMETERS = ("S1", "S2", "S4")
CALIBRATION_SPEED_M_S = 5.0
#: The columns (model, method) of a row.
COLUMNS = (("before", "crossing"), ("scale", "crossing"), ("shape", "crossing"), ("shape", "paper"))


def field_truth(spec):
    """The preset's slab as realistic setting 2's truth (module docstring)."""
    from ..bridge.fe_beam import rotational_stiffness_for_moment_reduction
    from .accuracy import FIELD_MOMENT_REDUCTION, FIELD_SOFTENED_ZONE

    k_r = rotational_stiffness_for_moment_reduction(FIELD_MOMENT_REDUCTION, flexural_rigidity(spec), spec.length_m)
    return dataclasses.replace(spec, damping_ratio=0.03, support_rotational_stiffness=k_r,
                               softened_zone=SoftenedZone(*FIELD_SOFTENED_ZONE))


def nominal_model(spec):
    """The nominal pinned slab of the preset, coarser and with fewer modes (module docstring)."""
    return dataclasses.replace(spec, n_modes=10, nx=24, ny=16, damping_ratio=0.02)


def _calibrations(truth, truth_spec, case, settings, kin, cache_dir, memo: dict) -> tuple:
    """The scale and shape calibrations from one crawl run of the case's first vehicle, recorded at every
    station of the case, and the three models; presets whose calibration run is the same (vehicle, road,
    stations, noise, response) share them."""
    calib_vehicle = dataclasses.replace(case.vehicles[0], speed_m_s=CALIBRATION_SPEED_M_S)
    settings = dataclasses.replace(settings, stations=tuple(s.name for s in case.stations))
    key = repr((calib_vehicle, case.road, case.stations, case.settings, settings.stations, settings.noise,
                settings.response, settings.strain_formula))
    if key not in memo:
        runs = calibration_runs(truth, (calib_vehicle,), case.road, case.stations, case.settings, settings, kin)
        nominal = nominal_model(case.bridge)
        scale = calibrate(modal_model(nominal, cache_dir=cache_dir), ModelError(), case.stations, settings, runs)
        update = update_support(nominal, case.stations, settings, runs, cache_dir=cache_dir)
        shape = calibrate(modal_model(update.spec, cache_dir=cache_dir), ModelError(), case.stations, settings, runs)
        models = {"before": modal_model(nominal, cache_dir=cache_dir),
                  "scale": build_model(IdentificationModel(bridge=nominal), truth_spec, cache_dir, error=scale.error),
                  "shape": build_model(IdentificationModel(bridge=update.spec), truth_spec, cache_dir,
                                       error=shape.error)}
        memo[key] = (models, {"scale": scale.to_dict(), "shape": {**shape.to_dict(), "update": update.to_dict()}})
    return memo[key]


def _row_errors(name: str, seed: int, cache_dir=None, memo: dict | None = None) -> dict:
    """Per column, the axles' errors (%) and skills, and the calibrations, of one preset at one seed."""
    from .accuracy import DETECTORS_M

    case_dict = presets.preset(name)
    case_dict["road"]["seed"] = seed  # the road and noise seeds, as Table 2's rows
    case_dict["identification"].setdefault("noise", {})["seed"] = seed
    case = presets.case_from_dict(case_dict)
    truth_spec = field_truth(case.bridge)
    truth = modal_model(truth_spec, cache_dir=cache_dir)
    ident = case.identification
    if ident.inertia != "none":
        ident = dataclasses.replace(ident, inertia="sensors", accelerometers=ACCELEROMETERS)
    settings = dataclasses.replace(ident, strain_formula=case.settings.strain_formula)
    kin = KinematicsSpec(source="detectors", detectors=DetectorSpec(positions_m=DETECTORS_M, resolution_s=0.001))
    sim = simulate(truth, case.vehicles, case.road, case.stations, case.settings)
    meas = measurements_from_simulation(sim, settings)
    paths, _, _ = simulated_paths(case.vehicles, sim.time_s, kin)
    models, calibrations = _calibrations(truth, truth_spec, case, settings, kin, cache_dir, {} if memo is None else memo)
    out = {"calibration": calibrations}
    for model_name, method in COLUMNS:
        result = identify(models[model_name], case.stations, meas, paths, dataclasses.replace(settings, method=method))
        errors, skills = [], []
        for a, ax in enumerate(sim.axles):
            force = result.axles[a].identified_force_n
            errors.append(axle_errors(ax.position_x_m, force, ax.true_force_n, truth.length_m)[0])
            skills.append(dynamic_skill(force, ax.true_force_n, ax.static_load_n, on_span(ax.position_x_m,
                                                                                            truth.length_m)))
        out[f"{model_name}_{method}"] = {"error_percent": errors, "skill": skills}
    return out


def table2_field(seeds: Sequence[int] = FIELD_SEEDS, names: Sequence[str] | None = None,
                 progress: Callable[[float], None] | None = None, cache_dir=None) -> dict:
    """Every preset (or those of ``names``) in realistic setting 2: ``{"rows": [...], "seeds", "runtime_s",
    "setting"}``, a row per preset and axle with each column's mean error over the seeds (and per seed), the
    best method's skill after the shape calibration, and the calibrations found per seed."""
    started = time.perf_counter()
    names = list(presets.names() if names is None else names)
    per, memo = {}, {}
    for i, (name, seed) in enumerate((n, s) for n in names for s in seeds):
        per[(name, seed)] = _row_errors(name, seed, cache_dir, memo)
        if progress is not None:
            progress((i + 1) / (len(names) * len(seeds)))
    rows = []
    for name in names:
        runs = [per[(name, s)] for s in seeds]
        for a in range(len(runs[0]["shape_crossing"]["error_percent"])):
            row = {"id": name, "response": "deflection", "axle": a}
            for model_name, method in COLUMNS:
                key = f"{model_name}_{method}"
                vals = [r[key]["error_percent"][a] for r in runs]
                row[f"{key}_percent"] = float(np.mean(vals))
                row[f"{key}_percent_per_seed"] = [float(v) for v in vals]
            skill = np.array([r["shape_crossing"]["skill"][a] for r in runs], dtype=float)
            row["shape_crossing_skill"] = float(np.mean(skill[np.isfinite(skill)])) if np.isfinite(skill).any() \
                else None
            if a == 0:
                row["calibration_per_seed"] = [r["calibration"] for r in runs]
            rows.append(row)
    return {"setting": "field", "rows": rows, "seeds": list(seeds), "runtime_s": time.perf_counter() - started,
            "description": __doc__.split("For each preset and road/noise seed:")[1].split("The error is")[0].strip()}


def table2_field_markdown(result: dict) -> str:
    """The rows as the markdown table of docs/accuracy.md."""
    lines = ["# Table 2 in realistic setting 2 (\"field\")", "",
             (f"Error % (eq. 28, full crossing, deflection), mean over road/noise seeds {result['seeds']}; "
              "best method = whole-crossing. Shape calibration: supports' rotational stiffness and a stiffness "
              "segment, then the scale factors."), "",
             ("| Case | Axle | before calibration: best | scale calibration: best | shape calibration: best | "
              "shape calibration: paper's method | skill, shape: best | end share r | segment (m, factor) | "
              "residual % (pinned → shape) |"), "|---|---|---|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        cal = ""
        if "calibration_per_seed" in r:
            ups = [c["shape"]["update"] for c in r["calibration_per_seed"]]
            segs = [u["segment"] for u in ups]
            seg_txt = ", ".join("none" if s is None else f"{s['start_m']:g}–{s['end_m']:g} × {s['factor']:.2f}"
                                for s in segs)
            cal = (f"{np.mean([u['moment_reduction'] for u in ups]):.3f} | {seg_txt} | "
                   f"{np.mean([u['residual_before_percent'] for u in ups]):.2f} → "
                   f"{np.mean([u['residual_percent'] for u in ups]):.2f}")
        else:
            cal = " | | "
        skill = "–" if r["shape_crossing_skill"] is None else f"{r['shape_crossing_skill']:.2f}"
        lines.append(f"| {r['id']} | {r['axle']} | " + " | ".join(
            f"{r[f'{m}_{k}_percent']:.2f}" for m, k in COLUMNS) + f" | {skill} | {cal} |")
    lines += ["", f"Runtime: {result['runtime_s']:.0f} s.", ""]
    return "\n".join(lines)


def write_field_outputs(result: dict, out_dir) -> list:
    """``table2_field.json`` and ``table2_field.md`` in ``out_dir``."""
    from pathlib import Path

    from ..fileio import atomic_write, write_json_atomic

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [write_json_atomic(result, out / "table2_field.json"),
            atomic_write(out / "table2_field.md", lambda fh: fh.write(table2_field_markdown(result).encode()))]
