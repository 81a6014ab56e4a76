"""95 % intervals on the study's identified static weights, and how often they hold the truth.

Each truck's static axle weights (the best method's static stage) get the covariance the traffic
stream's weighing uses (:func:`core.wim.weigh.static_covariance`): the least-squares covariance of
constant axle loads fitted to the records net of the inertia term, with the residual's correlation
over time taken into account (the HAC sandwich of Newey & West, pre-whitened), so that the noise
level and the misfit the records show set the width (one covariance for the axles, one for sums of
axles, :func:`core.wim.weigh.static_covariances`). The relative model uncertainty ``u`` (the study's:
the calibration's fit residual and ``StudySetting.model_uncertainty`` in quadrature,
:func:`band_uncertainty`) adds the weighing's model term in three parts
(:func:`core.wim.weigh.model_scale_covariance`, :func:`model_parts`): a **scale** part
``u_s² W Wᵀ`` with ``u_s = SCALE_SHARE · u`` (``(u_s·W)²`` to an axle's variance, ``(u_s·ΣW)²`` to a
group's or the gross weight's, since a scale error moves every axle alike) and a **redistribution**
part with ``u_r = REDISTRIBUTION_SHARE · u`` that moves load between a truck's axles and keeps its
total (``u_r² W_a² (1 − W_a²/ΣW²)`` to an axle, nothing to the gross weight), and the same
redistribution inside each tandem or tridem with ``u_g = GROUP_SPLIT_SHARE · u`` (nothing to the
group's total: the split one crossing leaves most open). The calibration's
residual after the support update is mostly shape error (load moved between axles), not scale
error, hence the split; the three shares are tuned on populations 7 and 8 (docs/method.md). Groups
and the gross weight sum the axles' covariance.
A 95 % interval is ``W ± 1.96 σ``. The time-varying forces' 95 % bands are the identification's own
(:mod:`core.identification.uncertainty`), with the same ``u``; their coverage is the share of samples
of the true forces inside them.

The **coverage** is the share of trucks (gross weight), groups and axles whose true static load lies
inside its interval; a well-calibrated interval covers about 95 %, within the binomial spread of the
sample (``1.96 · √(0.95 · 0.05 / n)``). The intervals speak of what the records determine through the
model: a bias of the model (what calibration left) is in them only as far as ``u`` says.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..identification import build_problem
from ..wim.weigh import Z95, model_scale_covariance, static_covariances

#: The shares of the study's relative model uncertainty ``u`` (:func:`band_uncertainty`) taken as the
#: model's scale uncertainty and as its redistribution between a truck's axles (:func:`model_parts`);
#: tuned on the field setting's populations 7 and 8 (docs/method.md), never on the reported seeds.
SCALE_SHARE = 0.5
REDISTRIBUTION_SHARE = 3.5
#: The share of ``u`` taken as the split's uncertainty inside a tandem or tridem (a redistribution
#: between the axles of each group that keeps the group's total; :func:`model_parts`).
GROUP_SPLIT_SHARE = 10.0


def model_parts(model_uncertainty: float) -> tuple[float, float, float]:
    """The scale, redistribution and group-split parts ``(u_s, u_r, u_g)`` of a relative model
    uncertainty ``u``: ``(SCALE_SHARE · u, REDISTRIBUTION_SHARE · u, GROUP_SPLIT_SHARE · u)``."""
    u = float(model_uncertainty)
    return SCALE_SHARE * u, REDISTRIBUTION_SHARE * u, GROUP_SPLIT_SHARE * u


def static_intervals(model, stations, meas, paths, settings, best, static_n: np.ndarray, groups,
                     model_uncertainty: float = 0.0) -> dict:
    """One truck's 95 % intervals (N): ``axle`` and ``group`` (lists of ``[low, high]``; the groups of more
    than one axle), ``gross``, and the axles' standard deviations ``axle_std_n``. The covariance is the
    stream weighing's (:func:`core.wim.weigh.static_covariances`: one for axles, one for sums of axles)
    plus its model term :func:`core.wim.weigh.model_scale_covariance` with the scale, redistribution and
    group-split parts of ``u`` (:func:`model_parts`)."""
    by_name = {s.name: s for s in stations}
    used = [by_name[n] for n in settings.stations]
    problem = build_problem(model, used, meas, paths, replace(settings, influence=best.influence or "auto"),
                            all_stations=stations)
    _, C, C_sums = static_covariances(problem)
    w = np.asarray(static_n, dtype=float)
    u_s, u_r, u_g = model_parts(model_uncertainty)
    grouped = [list(g) for g in groups if len(g) > 1]
    # the truck's scale and redistribution parts, then the split inside each group (its total kept)
    scale = model_scale_covariance(w, u_s, u_r) + model_scale_covariance(w, 0.0, u_g, grouped)
    C, C_sums = C + scale, C_sums + scale

    def interval(value, var):
        half = Z95 * math.sqrt(max(float(var), 0.0))
        return [float(value - half), float(value + half)]

    return {"axle": [interval(w[a], C[a, a]) for a in range(w.size)],
            "group": [interval(w[g].sum(), C_sums[np.ix_(g, g)].sum()) for g in grouped],
            "gross": interval(w.sum(), (C if w.size == 1 else C_sums).sum()),
            "axle_std_n": np.sqrt(np.clip(np.diag(C), 0.0, None)).tolist(),
            "model_uncertainty": float(model_uncertainty), "scale_uncertainty": u_s,
            "redistribution_uncertainty": u_r, "group_split_uncertainty": u_g}


def band_samples(res, ident, length_m: float, model_uncertainty: float = 0.0) -> dict | None:
    """How many samples of a truck's true time-varying forces lie inside their 95 % bands
    (:meth:`core.identification.IdentificationResult.force_bands`): ``inside`` and ``n`` over every
    axle's steps on the span (``0 < x < L``), ``group_inside`` and ``group_n`` over each group total's
    steps with all its axles on; None when the method gives no band."""
    got = ident.force_bands(model_uncertainty)
    if got is None:
        return None
    std, groups = got

    def count(F, truth, sd, on):
        ok = on & np.isfinite(F) & np.isfinite(sd)
        return int(np.count_nonzero(np.abs(F[ok] - truth[ok]) <= Z95 * sd[ok])), int(np.count_nonzero(ok))

    def on(a):
        x = np.asarray(res.axles[a].position_x_m, dtype=float)
        return (x > 0.0) & (x < length_m)

    F = [np.asarray(ax.identified_force_n, dtype=float) for ax in ident.axles]
    axle = [count(F[a], np.asarray(ax.true_force_n, dtype=float), std[:, a], on(a)) for a, ax in enumerate(res.axles)]
    group = [count(np.sum([F[a] for a in g], axis=0), np.sum([res.axles[a].true_force_n for a in g], axis=0), sd,
                   np.logical_and.reduce([on(a) for a in g])) for g, sd in groups]
    return {"inside": sum(c[0] for c in axle), "n": sum(c[1] for c in axle),
            "group_inside": sum(c[0] for c in group), "group_n": sum(c[1] for c in group),
            "model_uncertainty": float(model_uncertainty)}


def band_uncertainty(calibration, model_uncertainty: float = 0.0) -> float:
    """The relative model uncertainty of a study's bands: the calibration's fit residual (as a single
    result's bands, :func:`core.simulation.results.model_uncertainty_of`) and the setting's ``u``, in
    quadrature."""
    resid = 0.0 if calibration is None else float(calibration.residual_percent) / 100.0
    return math.hypot(resid if math.isfinite(resid) else 0.0, float(model_uncertainty))


def truck_coverage(truck, intervals: dict, samples: dict | None = None) -> dict:
    """Whether each interval holds the truck's true static load (gross, per group, per axle), and the
    count of force samples inside their bands (:func:`band_samples`), when given."""
    loads = np.asarray(truck.axle_loads_n, dtype=float)

    def inside(iv, value):
        return bool(iv[0] <= value <= iv[1])

    out = {"gross": inside(intervals["gross"], loads.sum()),
           "group": [inside(iv, loads[list(g)].sum())
                     for iv, g in zip(intervals["group"], [g for g in truck.groups if len(g) > 1])],
           "axle": [inside(iv, loads[a]) for a, iv in enumerate(intervals["axle"])]}
    if samples is not None:
        out["samples"] = samples
    return out


def coverage_summary(rows: list[dict], model_uncertainty: float = 0.0) -> dict:
    """The study's ``coverage`` block: shares 0..1 of ``gross_weight`` (trucks), ``group`` and ``axle``, their
    counts, and the binomial half-width of a 95 % coverage at each count; ``samples`` and ``group_samples``:
    the share of the time-varying forces' samples (every axle's; every group total's) inside their 95 %
    bands, over ``n.samples`` (``n.group_samples``) samples of the trucks whose method gives bands (None
    when none does). Samples of one crossing are correlated in time: the binomial half-width of a
    share of samples is not given (it would be far too narrow); the trucks' spread of it is
    (``samples_by_truck``)."""
    def share(values):
        v = np.asarray(values, dtype=bool)
        return (float(v.mean()) if v.size else None), int(v.size)

    gross, n_g = share([r["coverage"]["gross"] for r in rows if "coverage" in r])
    group, n_gr = share([c for r in rows if "coverage" in r for c in r["coverage"]["group"]])
    axle, n_a = share([c for r in rows if "coverage" in r for c in r["coverage"]["axle"]])
    counted = [r["coverage"]["samples"] for r in rows if (r.get("coverage") or {}).get("samples") is not None]

    def pooled(inside, n):
        total = sum(c[n] for c in counted)
        return (sum(c[inside] for c in counted) / total if total else None), total

    samples, n_s = pooled("inside", "n")
    group_samples, n_gs = pooled("group_inside", "group_n")
    per_truck = np.array([c["inside"] / c["n"] for c in counted if c["n"]], dtype=float)

    def spread(n):
        return None if not n else float(Z95 * math.sqrt(0.95 * 0.05 / n))

    return {"gross_weight": gross, "group": group, "axle": axle, "samples": samples, "group_samples": group_samples,
            "n": {"gross_weight": n_g, "group": n_gr, "axle": n_a, "samples": n_s, "group_samples": n_gs},
            "binomial_half_width": {"gross_weight": spread(n_g), "group": spread(n_gr), "axle": spread(n_a)},
            "samples_by_truck": None if not per_truck.size else
            {"min": float(per_truck.min()), "median": float(np.median(per_truck)), "max": float(per_truck.max()),
             "n": int(per_truck.size)},
            "level": 0.95, "model_uncertainty": model_uncertainty,
            "scale_uncertainty": model_parts(model_uncertainty)[0],
            "redistribution_uncertainty": model_parts(model_uncertainty)[1],
            "group_split_uncertainty": model_parts(model_uncertainty)[2],
            "method": "best method's static weights; least-squares covariance of constant loads with the "
                      "residual's autocorrelation (HAC), as the stream weighing's, plus the model's scale "
                      "part (every axle alike) and redistribution parts (between a truck's axles, its "
                      "total kept; between a group's axles, its total kept)",
            "samples_model_uncertainty": counted[0].get("model_uncertainty") if counted else None,
            "samples_method": "the best method's 95 % bands on the time-varying forces (core.identification."
                              "uncertainty), model uncertainty the calibration's residual"}
