"""Results of a simulated crossing, and their JSON form (schema ``axleload.result/1``).

Units are SI: deflection (m, downward positive), strain (bottom fibre, longitudinal, tension
positive, dimensionless), acceleration (m/s², downward positive), forces (N, compression positive).
"""
from __future__ import annotations

import io
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..fileio import atomic_write

RESULT_SCHEMA = "axleload.result/1"
#: The two-sided 95 % quantile of the standard normal distribution (the bands' half-width in σ).
Z95 = 1.959963984540054
#: The identification scores of an axle a summary keeps (:meth:`SimulationResult.summary`).
SUMMARY_SCORES = ("error_percent", "error_percent_trimmed", "static_weight", "static_weight_error_percent")


@dataclass(frozen=True)
class AxleResult:
    """One axle's path and its interaction force history."""

    vehicle: int
    axle: int
    position_x_m: np.ndarray
    lateral_position_m: float
    static_load_n: float
    true_force_n: np.ndarray
    wheel_released: np.ndarray  # True where a wheel of this axle had lost contact


@dataclass(frozen=True)
class StationResponse:
    x_m: float
    y_m: float
    deflection_m: np.ndarray
    strain: np.ndarray | None
    acceleration_m_s2: np.ndarray


@dataclass(frozen=True)
class SimulationResult:
    """Everything a crossing produced.

    Attributes
    ----------
    time_s : ndarray (n_t,)
    frequencies_hz : ndarray (n_modes,)
    axles : list of AxleResult
    stations : dict of name → StationResponse
    modal_displacement, modal_velocity, modal_acceleration : ndarray (n_t, n_modes)
        Modal coordinates q, q̇, q̈ (mass-normalised modes).
    vehicle_displacement : ndarray (n_t, n_vehicle_dof)
    road : RoadProfile
        The profile the wheels ran over.
    bridge_length_m : float
    vehicle_velocity : ndarray (n_t, n_vehicle_dof) or None
        Rates of the vehicle DOFs (with ``modal_displacement``, ``modal_velocity`` and
        ``vehicle_displacement`` the whole state at every step: where a continued run starts).
    """

    time_s: np.ndarray
    frequencies_hz: np.ndarray
    axles: list[AxleResult]
    stations: dict[str, StationResponse]
    modal_displacement: np.ndarray
    modal_velocity: np.ndarray
    modal_acceleration: np.ndarray
    vehicle_displacement: np.ndarray
    road: Any = None
    bridge_length_m: float = 0.0
    bridge_width_m: float = 0.0
    static_correction: bool = False
    identification: Any = None  # core.identification.IdentificationResult, when identified
    extra: dict = field(default_factory=dict)
    vehicle_velocity: np.ndarray | None = None

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Every time series as named arrays (:func:`result_arrays` of :meth:`to_dict`)."""
        return result_arrays(self.to_dict())

    def summary(self) -> dict:
        """The run in a few numbers (a sweep's table row), without its time histories.

        Returns
        -------
        dict
            ``n_steps``; per axle ``vehicle``, ``axle``, ``static_load`` (N), ``max_force`` (peak
            interaction force, N) and, when identified, ``error_percent``,
            ``error_percent_trimmed``, ``static_weight`` (N) and ``static_weight_error_percent``;
            per station ``max_deflection`` (m, downward positive). The same values as the fields
            of :meth:`to_dict` they come from, at a fraction of its cost.
        """
        scores = ([{}] * len(self.axles) if self.identification is None
                  else axle_scores(self.identification, self.axles, self.bridge_length_m))
        axles = []
        for ax, score in zip(self.axles, scores):
            row = {"vehicle": ax.vehicle, "axle": ax.axle, "static_load": ax.static_load_n}
            row.update((key, score[key]) for key in SUMMARY_SCORES if key in score)
            if ax.true_force_n.size:
                row["max_force"] = float(ax.true_force_n.max())
            axles.append(row)
        stations = {name: {"max_deflection": float(st.deflection_m.max()) if st.deflection_m.size else None}
                    for name, st in self.stations.items()}
        return {"n_steps": int(self.time_s.size), "axles": axles, "stations": stations}

    def to_dict(self) -> dict:
        """The result as plain JSON-ready data (schema ``axleload.result/1``)."""
        axles = []
        for ax in self.axles:
            entry = {
                "vehicle": ax.vehicle, "axle": ax.axle, "position_x": ax.position_x_m.tolist(),
                "lateral_position": ax.lateral_position_m, "static_load": ax.static_load_n,
                "true_force": ax.true_force_n.tolist(),
            }
            if ax.wheel_released.any():
                entry["contact_lost_steps"] = int(ax.wheel_released.sum())
            axles.append(entry)
        stations = {
            name: {
                "x": st.x_m, "y": st.y_m, "deflection": st.deflection_m.tolist(),
                "strain": None if st.strain is None else st.strain.tolist(),
                "acceleration": st.acceleration_m_s2.tolist(),
            }
            for name, st in self.stations.items()
        }
        out = {
            "schema": RESULT_SCHEMA,
            "time": self.time_s.tolist(),
            "modes": {"frequencies_hz": self.frequencies_hz.tolist()},
            "bridge": {"length": self.bridge_length_m, "width": self.bridge_width_m},
            "axles": axles,
            "stations": stations,
            "static_correction": self.static_correction,
        }
        if self.identification is not None:
            out["identification"] = identification_summary(self.identification, self.axles, self.bridge_length_m,
                                                            axles)
        out.update(self.extra)
        return out


INERTIA_LABELS = {
    "none": "not considered (conventional B-WIM)",
    "full": "whole-bridge accelerations from the simulation (the paper's idealisation; no field installation has these)",
    "sensors": "estimated from the named accelerometers by modal expansion",
}


#: How a result says that the identification used the simulating model itself (no model error).
MODEL_NOT_GIVEN = "simulating model, no model error (the idealised inverse problem)"
#: ... and that the axle paths were the simulation's own.
KINEMATICS_EXACT = "exact axle paths (known speed, spacings and entry time)"


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def _listed(values: np.ndarray) -> list:
    """Array → JSON list with null where there is no value (NaN)."""
    values = np.asarray(values, dtype=float)
    out = values.tolist()
    for i in np.flatnonzero(~np.isfinite(values)).tolist():
        out[i] = None
    return out


def identification_summary(ident, true_axles, length_m: float, axle_entries: list[dict]) -> dict:
    """Add identified forces and errors to each axle entry; return the run's identification block.

    ``true_axles`` may be None (measured data): then no errors are given.
    """
    from .metrics import cost323_class

    s = ident.settings
    for entry, ax, score in zip(axle_entries, ident.axles, axle_scores(ident, true_axles, length_m)):
        entry["identified_force"] = _listed(ax.identified_force_n)
        entry.update(score)
    bands = force_bands(ident, true_axles, length_m, axle_entries)
    vehicles = []
    for v, gross in sorted(ident.gross_weight_n.items()):
        row = {"vehicle": v, "gross_weight": gross}
        if true_axles is not None:
            true_gross = sum(a.static_load_n for a in true_axles if a.vehicle == v)
            err = 100.0 * (gross - true_gross) / true_gross
            row.update(true_gross_weight=true_gross, error_percent=err, cost323_class=cost323_class(err, "gross"))
        vehicles.append(row)
    return {
        "method": s.method, "response": s.response, "stations": list(s.stations), "inertia": s.inertia,
        "inertia_source": INERTIA_LABELS.get(s.inertia, s.inertia), "accelerometers": list(s.accelerometers),
        "influence": s.influence, "regularization": ident.regularization.value,
        "regularization_rule": ident.regularization.rule, "regularization_meaning": ident.regularization.meaning,
        "noise": {"level": s.noise.level, "model": s.noise.model, "seed": s.noise.seed},
        "trim_fraction": s.trim_fraction, "vehicles": vehicles,
        "warnings": list(ident.warnings), "conditioning": _conditioning(ident.conditioning),
        "influence_used": ident.influence,
        "influence_residual_percent": dict(ident.influence_residuals),
        "residual": None if ident.residual is None else ident.residual.to_dict(),
        "model": {"label": MODEL_NOT_GIVEN, "simulating_model": True},
        "kinematics": {"source": "exact", "label": KINEMATICS_EXACT},
        **bands,
        **dict(ident.extra),
    }


#: What a result says its 95 % bands are (docs/method.md, "Bands on the identified forces").
BAND_METHOD = {"crossing": "posterior band of the Bayesian reading of the whole-crossing Tikhonov solution: "
                           "(AᵀA + αDᵀD + βI)⁻¹ s², s² the residual per degree of freedom of the noise-weighted "
                           "records",
               "paper": "covariance of each step's Tikhonov estimate under the records' noise, plus its "
                        "shrinkage towards zero at the axle's load level"}


def model_uncertainty_of(ident) -> tuple[float, str]:
    """The relative model uncertainty a result's bands add, and where it comes from: the calibration's
    fit residual when the identification model was calibrated, else none stated."""
    calib = (ident.extra.get("model") or {}).get("calibration") or {}
    resid = calib.get("residual_percent")
    if resid is not None and np.isfinite(resid):
        return float(resid) / 100.0, "the calibration's fit residual"
    return 0.0, "none stated (no calibration)"


def _skill_fields(identified, true, static_load, mask) -> dict:
    """``error_identified_percent``, ``error_constant_percent`` (eq. 28 both) and ``dynamic_skill``."""
    from .metrics import constant_error_percent, dynamic_skill, error_percent

    return {"error_identified_percent": _finite(error_percent(identified, true, mask)),
            "error_constant_percent": _finite(constant_error_percent(static_load, true, mask)),
            "dynamic_skill": _finite(dynamic_skill(identified, true, static_load, mask))}


def force_bands(ident, true_axles, length_m: float, axle_entries: list[dict]) -> dict:
    """Add each axle's 95 % band (``band``: ``low``, ``high``, N, null off the span) and, against
    ``true_axles``, its dynamic skill to the axle entries; return the identification block's ``bands``
    (what they are; None for a method without bands) and ``groups`` (each group's total force, its band
    (None without) and skill)."""
    from .metrics import on_span

    got = ident.force_bands(model_uncertainty_of(ident)[0]) if hasattr(ident, "force_bands") else None
    F = [np.asarray(ax.identified_force_n, dtype=float) for ax in ident.axles]
    on = None if true_axles is None else [on_span(np.asarray(t.position_x_m, dtype=float), length_m)
                                          for t in true_axles]
    for i, entry in enumerate(axle_entries):
        if got is not None:
            entry["band"] = {"low": _listed(F[i] - Z95 * got[0][:, i]), "high": _listed(F[i] + Z95 * got[0][:, i])}
        if on is not None:
            t = true_axles[i]
            entry.update(_skill_fields(F[i], t.true_force_n, t.static_load_n, on[i]))
    u, source = model_uncertainty_of(ident)
    out = {"bands": None if got is None else {"level": 0.95, "method": BAND_METHOD.get(ident.method, ident.method),
                                              "model_uncertainty": u, "model_uncertainty_source": source}}
    groups = []
    pairs = got[1] if got is not None else [(g, None) for g in getattr(ident, "groups", [])]
    for g, std in pairs:
        total = np.sum([F[a] for a in g], axis=0)
        row = {"vehicle": ident.axles[g[0]].vehicle, "axles": [ident.axles[a].axle for a in g],
               "identified_force": _listed(total), "band": None if std is None else
               {"low": _listed(total - Z95 * std), "high": _listed(total + Z95 * std)}}
        if on is not None:
            true_total = np.sum([np.asarray(true_axles[a].true_force_n, dtype=float) for a in g], axis=0)
            row["true_force"] = true_total.tolist()
            row.update(_skill_fields(total, true_total, sum(true_axles[a].static_load_n for a in g),
                                     np.logical_and.reduce([on[a] for a in g])))
        groups.append(row)
    out["groups"] = groups
    return out


def axle_scores(ident, true_axles, length_m: float) -> list[dict]:
    """Per identified axle, how well it was identified: ``error_percent`` and ``error_percent_trimmed``
    (against ``true_axles``; None when no step lies inside the trimmed window), ``static_weight``
    (N) and, against the true static load, ``static_weight_error_percent`` and its COST 323 class.

    ``true_axles`` may be None (measured data): then only the static weights are given.
    """
    from .metrics import axle_errors, cost323_class

    scores = []
    for i, ax in enumerate(ident.axles):
        score = {}
        if true_axles is not None:
            t = true_axles[i]
            full, trimmed = axle_errors(t.position_x_m, ax.identified_force_n, t.true_force_n, length_m,
                                        ident.settings.trim_fraction)
            # No step inside the trimmed window (a very coarse time step): no error, not NaN.
            score["error_percent"] = _finite(full)
            score["error_percent_trimmed"] = _finite(trimmed)
        if ax.static_weight_n is not None:
            score["static_weight"] = ax.static_weight_n
            if true_axles is not None:
                err = 100.0 * (ax.static_weight_n - true_axles[i].static_load_n) / true_axles[i].static_load_n
                score["static_weight_error_percent"] = err
                score["static_weight_cost323_class"] = cost323_class(err, "axle")
        scores.append(score)
    return scores


def _conditioning(cond) -> dict | None:
    """The condition numbers for the result JSON (None where not defined)."""
    if cond is None:
        return None
    finite = cond.per_step[np.isfinite(cond.per_step)]
    return {"whole_crossing": _finite(cond.whole_crossing),
            "per_step_max": _finite(float(finite.max())) if finite.size else None,
            "per_step_median": _finite(float(np.median(finite))) if finite.size else None}


# ------------------------------------------------------------------------------------------------
# Export: a result document's time series as named arrays, NPZ and CSV (the JSON is to_dict)


#: Unit of each exported series, by the last part of its name.
EXPORT_UNITS = {"position_x": "m", "true_force": "N", "identified_force": "N", "band_low": "N", "band_high": "N",
                "deflection": "m", "strain": "-", "acceleration": "m/s2"}


def result_arrays(result: dict) -> dict[str, np.ndarray]:
    """Every time series of a result (schema ``axleload.result/1``) as named arrays.

    Names: ``time``, ``v{vehicle}.a{axle}.{position_x|true_force|identified_force|band_low|band_high}``,
    the groups' totals ``v{vehicle}.g{first}-{last}.{identified_force|true_force|band_low|band_high}``,
    ``{station}.{deflection|strain|acceleration}``; missing values (off the bridge) are NaN.
    """
    def series(values):
        return np.array([np.nan if v is None else v for v in values], dtype=float)

    out = {"time": np.asarray(result["time"], dtype=float)}
    groups = [(f"v{g['vehicle']}.g{g['axles'][0]}-{g['axles'][-1]}", g)
              for g in (result.get("identification") or {}).get("groups", [])]
    for prefix, ax in [(f"v{ax['vehicle']}.a{ax['axle']}", ax) for ax in result.get("axles", [])] + groups:
        for key in ("position_x", "true_force", "identified_force"):
            if ax.get(key) is not None:
                out[f"{prefix}.{key}"] = series(ax[key])
        if ax.get("band") is not None:
            out[f"{prefix}.band_low"], out[f"{prefix}.band_high"] = series(ax["band"]["low"]), series(ax["band"]["high"])
    for name, st in result.get("stations", {}).items():
        for key in ("deflection", "strain", "acceleration"):
            if st.get(key) is not None:
                out[f"{name}.{key}"] = np.asarray(st[key], dtype=float)
    return out


def unit_of(name: str) -> str:
    """Unit of an exported series (``"time"`` → s, ``"S5.deflection"`` → m)."""
    return "s" if name == "time" else EXPORT_UNITS.get(name.rsplit(".", 1)[-1], "")


def write_npz_atomic(arrays: dict[str, np.ndarray], path: str | os.PathLike) -> Path:
    """Write arrays to ``path`` (compressed NPZ), atomically."""
    return atomic_write(path, lambda fh: np.savez_compressed(fh, **arrays))


def read_npz(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The arrays of an NPZ written by :func:`write_npz_atomic`."""
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def csv_rows(arrays: dict[str, np.ndarray], chunk: int = 2000) -> Iterator[str]:
    """CSV text in chunks: a header with units, then one row per time step (empty = no value)."""
    names = list(arrays)
    yield ",".join(f"{n} [{unit_of(n)}]" for n in names) + "\n"
    cols = np.column_stack([arrays[n] for n in names])
    for start in range(0, cols.shape[0], chunk):
        buf = io.StringIO()
        for row in cols[start:start + chunk]:
            buf.write(",".join("" if not np.isfinite(v) else repr(float(v)) for v in row))
            buf.write("\n")
        yield buf.getvalue()
