"""How well the identified loads explain the records: the method checks itself.

After a strategy has solved ``R = H F``, the response the identified loads predict through the model
is ``H F`` plus the bridge's own (inertia, damping) part that was subtracted. The **residual** is the
records minus that prediction. It is reported two ways:

* relative to the records: ``‖residual‖ / ‖records‖ × 100`` (%), over every station and sample;
* relative to the noise level the records show: ``rms(residual) / σ``, with σ the white-noise level
  estimated per channel from second differences (:func:`~core.identification.crossing.noise_std`).

A regularised solution leaves about the noise as residual (ratio ≈ 1); an influence shape that does
not fit the bridge, or axle paths that are off, leave more, where the records are redundant (more
stations than axles on the span at once: with as many unknowns as records per step any model fits).
A global stiffness error never shows: it scales every influence value alike and the loads absorb it;
only a truck of known weight reveals it (:mod:`core.field.calibration`). A residual both well above the noise
(:data:`WARN_NOISE_RATIO`) and a visible share of the records (:data:`WARN_RELATIVE_PERCENT`) becomes
a warning: clean simulated records have almost no noise, so the ratio alone would flag a regularisation
bias of 0.01 %.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: rms(residual) / noise level above which the records are not explained by the loads and the model.
#: Chosen on a 24×16 slab, four stations, noise seeds 11–13 (not the reported seeds): with the
#: simulating model the ratio is 1.00–1.04 at 2 % and 5 % noise; records of a four-mode bridge
#: without its static part, identified through the static influence, give 1.76 at 2 % noise.
WARN_NOISE_RATIO = 1.5
#: ... and the residual must also be this share of the records (%), so clean data is not flagged for
#: a regularisation bias far below any sensor's noise.
WARN_RELATIVE_PERCENT = 1.0


@dataclass(frozen=True)
class Residual:
    """Records minus the response predicted by the identified loads and the model.

    Attributes
    ----------
    relative_percent : float
        ``‖residual‖ / ‖records‖ × 100`` over every station and sample.
    noise_ratio : float
        ``rms(residual) / σ_noise`` (σ estimated from the records); inf for noise-free records.
    noise_percent : float
        The noise level the records show, ``σ_noise / rms(records) × 100``.
    per_station_percent : dict
        Station name → that station's relative residual (%).
    inertia_percent : float or None
        The bridge's own (inertia, damping) response that was subtracted from the records,
        ``‖part‖ / ‖records‖ × 100``; None when not known.
    """

    relative_percent: float
    noise_ratio: float
    noise_percent: float
    per_station_percent: dict
    inertia_percent: float | None = None

    @property
    def well_above_noise(self) -> bool:
        return self.noise_ratio > WARN_NOISE_RATIO and self.relative_percent > WARN_RELATIVE_PERCENT

    def to_dict(self) -> dict:
        ratio = self.noise_ratio if np.isfinite(self.noise_ratio) else None
        return {"relative_percent": self.relative_percent, "noise_ratio": ratio, "noise_percent": self.noise_percent,
                "per_station_percent": dict(self.per_station_percent)}


def residual_of(problem, forces_n: np.ndarray, records: np.ndarray, names) -> Residual:
    """The residual of a solved problem.

    Parameters
    ----------
    problem : Problem
        Scaled ``H`` and ``R`` (records minus the bridge's own part, divided by ``h_scale``).
    forces_n : ndarray (n_t, n_a)
        Identified loads (NaN off the span).
    records : ndarray (n_t, n_s)
        The raw records of the stations used (physical units).
    names : sequence of str
        Station names, in the order of the columns.
    """
    from .crossing import noise_std

    F = np.where(problem.on, np.nan_to_num(forces_n, nan=0.0), 0.0)
    predicted = np.einsum("tsa,ta->ts", problem.H, F)
    resid = (problem.R - predicted) * problem.h_scale  # physical units
    rec = np.asarray(records, dtype=float)
    norm_rec = float(np.linalg.norm(rec)) or 1.0
    sigma = noise_std(rec)
    rms_res = np.sqrt(np.mean(resid**2, axis=0))
    rms_rec = np.sqrt(np.mean(rec**2, axis=0))
    noise = float(np.sqrt(np.mean(sigma**2)))
    ratio = float(np.sqrt(np.mean(rms_res**2)) / noise) if noise > 0 else float("inf")
    per_station = {str(n): float(100.0 * r / max(q, 1e-300)) for n, r, q in zip(names, rms_res, rms_rec)}
    part = getattr(problem, "bridge_part", None)
    inertia = None if part is None else float(100.0 * np.linalg.norm(part) / norm_rec)
    return Residual(relative_percent=float(100.0 * np.linalg.norm(resid) / norm_rec), noise_ratio=ratio,
                    noise_percent=float(100.0 * noise / max(float(np.sqrt(np.mean(rms_rec**2))), 1e-300)),
                    per_station_percent=per_station, inertia_percent=inertia)


def residual_warning(res: Residual, inertia: str = "none") -> str | None:
    """A sentence for the result's warnings when the residual is well above the noise, else None.

    With the inertia term estimated from accelerometers (``inertia="sensors"``) and at least as large
    as the residual, the sentence says that the estimate can account for the residual by itself
    (and that it dominates it when the estimated term exceeds the records).
    """
    if not res.well_above_noise:
        return None
    head = (f"The records differ from the response the identified loads predict through the model by "
            f"{res.relative_percent:.2g} % ({res.noise_ratio:.3g} × the noise level the records show)")
    share = res.inertia_percent
    if inertia == "sensors" and share is not None and share >= res.relative_percent:
        verb = ("dominates the residual" if share > 100.0 else
                "is larger than the residual and can account for it by itself")
        return (f"{head}, and the inertia term estimated from the accelerometers, {share:.2g} % of the records, "
                f"{verb}: check the accelerometer layout (how many, and whether they tell the modes apart) and "
                "compare with inertia 'none'.")
    return (f"{head}: the bridge model or the axle paths do not explain these records; calibrate the model with "
            "a known truck, or check the stations, the influence model and the kinematics.")
