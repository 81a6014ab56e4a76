"""95 % intervals on the study's identified static weights, and how often they hold the truth.

Each truck's static axle weights (the best method's static stage) get the covariance the traffic
stream's weighing uses (:func:`core.wim.weigh.static_covariance`): the least-squares covariance of
constant axle loads fitted to the records net of the inertia term, with the residual's correlation
over time taken into account (the HAC sandwich of Newey & West, pre-whitened), so that the noise
level and the misfit the records show set the width. An optional relative model uncertainty ``u``
adds ``(u · W)²`` to each axle's variance. Groups and the gross weight sum the axles' covariance.
A 95 % interval is ``W ± 1.96 σ``.

The **coverage** is the share of trucks (gross weight), groups and axles whose true static load lies
inside its interval; a well-calibrated interval covers about 95 %, within the binomial spread of the
sample (``1.96 · √(0.95 · 0.05 / n)``). The intervals speak of what the records determine through the
model: a bias of the model (what calibration left) is not in them unless ``u`` says so.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..identification import build_problem
from ..wim.weigh import Z95, static_covariance


def static_intervals(model, stations, meas, paths, settings, best, static_n: np.ndarray, groups,
                     model_uncertainty: float = 0.0) -> dict:
    """One truck's 95 % intervals (N): ``axle`` and ``group`` (lists of ``[low, high]``; the groups of more
    than one axle), ``gross``, and the axles' standard deviations ``axle_std_n``."""
    by_name = {s.name: s for s in stations}
    used = [by_name[n] for n in settings.stations]
    problem = build_problem(model, used, meas, paths, replace(settings, influence=best.influence or "auto"),
                            all_stations=stations)
    _, C = static_covariance(problem)
    w = np.asarray(static_n, dtype=float)
    C = C + np.diag((model_uncertainty * w) ** 2)

    def interval(value, var):
        half = Z95 * math.sqrt(max(float(var), 0.0))
        return [float(value - half), float(value + half)]

    grouped = [list(g) for g in groups if len(g) > 1]
    return {"axle": [interval(w[a], C[a, a]) for a in range(w.size)],
            "group": [interval(w[g].sum(), C[np.ix_(g, g)].sum()) for g in grouped],
            "gross": interval(w.sum(), C.sum()),
            "axle_std_n": np.sqrt(np.clip(np.diag(C), 0.0, None)).tolist()}


def truck_coverage(truck, intervals: dict) -> dict:
    """Whether each interval holds the truck's true static load (gross, per group, per axle)."""
    loads = np.asarray(truck.axle_loads_n, dtype=float)

    def inside(iv, value):
        return bool(iv[0] <= value <= iv[1])

    return {"gross": inside(intervals["gross"], loads.sum()),
            "group": [inside(iv, loads[list(g)].sum())
                      for iv, g in zip(intervals["group"], [g for g in truck.groups if len(g) > 1])],
            "axle": [inside(iv, loads[a]) for a, iv in enumerate(intervals["axle"])]}


def coverage_summary(rows: list[dict], model_uncertainty: float = 0.0) -> dict:
    """The study's ``coverage`` block: shares 0..1 of ``gross_weight`` (trucks), ``group`` and ``axle``, their
    counts, and the binomial half-width of a 95 % coverage at each count. ``samples`` (the time-varying
    forces' bands) is None: no band is computed yet."""
    def share(values):
        v = np.asarray(values, dtype=bool)
        return (float(v.mean()) if v.size else None), int(v.size)

    gross, n_g = share([r["coverage"]["gross"] for r in rows if "coverage" in r])
    group, n_gr = share([c for r in rows if "coverage" in r for c in r["coverage"]["group"]])
    axle, n_a = share([c for r in rows if "coverage" in r for c in r["coverage"]["axle"]])

    def spread(n):
        return None if not n else float(Z95 * math.sqrt(0.95 * 0.05 / n))

    return {"gross_weight": gross, "group": group, "axle": axle, "samples": None,
            "n": {"gross_weight": n_g, "group": n_gr, "axle": n_a},
            "binomial_half_width": {"gross_weight": spread(n_g), "group": spread(n_gr), "axle": spread(n_a)},
            "level": 0.95, "model_uncertainty": model_uncertainty,
            "method": "best method's static weights; least-squares covariance of constant loads with the "
                      "residual's autocorrelation (HAC), as the stream weighing's"}
