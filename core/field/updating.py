"""Model updating with the supports' rotational stiffness as a parameter: a calibration that corrects shape.

:func:`~core.field.model.calibrate` scales the model (stiffness, mass, damping): it puts the gross
weight right but cannot change the shape of the influence surfaces, and a bridge whose supports are
partly fixed has a different shape (shorter, more peaked lines; other mode shapes). Calibrating the
influence lines alone (the matrix method) corrects the shape along the calibrated lane but gives no
modes, hence no inertia term, and only one line per lane and station. Here the model keeps its
modes: the one parameter the nominal model lacks, the rotational stiffness ``k_r`` of both
supported edges (:mod:`core.bridge.restraint`), is found by minimising the calibration's residual,
the misfit of the calibration records by the model's best-scaled static response to the weighed
truck, both low-passed at :data:`LOWPASS_FRACTION` of the model's first frequency (0.9 Hz on the
field setting's model). The cut is well below the calibration's own (half the first frequency):
what passes it is the crossing's quasi-static response, not the calibration truck's body bounce and
pitch (1.4 and 1.6 Hz), which dominate the residual above; on the field setting's calibration runs
(road seeds 5, 10 007 and 10 008) a stiffening segment at 2–4 m fitted better than the softened
zone at half the first frequency and worse at a tenth, where the truth's own shape fits best of
all. The parameter searched is the end restraint's share ``r`` of a central load's mid-span moment
on the equivalent beam (:func:`~core.bridge.fe_beam.rotational_stiffness_for_moment_reduction`,
``0 ≤ r ≤`` :data:`MAX_REDUCTION`), bounded and of the order of one, by a 10-point scan and a
bounded scalar search (golden section with parabolic steps, to :data:`TOLERANCE` in ``r``); the
other factors then come from :func:`~core.field.model.calibrate` on the updated model.

**A stiffness segment.** A deck cracked or stiffened in part has another shape again, which no end
restraint expresses. After the support search, one segment of the span may take its own bending
stiffness factor ``f`` (:class:`~core.bridge.restraint.SoftenedZone`): each segment of the
partitions of the span into :data:`SEGMENT_PARTITIONS` equal parts (3, 4 and 6: 13 candidate
segments, which need not contain the true zone) is scanned over :data:`FACTOR_GRID`, the best one
refined jointly with ``r`` (Nelder–Mead on ``(r, ln f)``); it is kept only when it lowers the
residual by at least :data:`MIN_GAIN` of the support-only residual (else the model has no segment:
a noisy residual is not read as a zone). The partitions, the grid, the gain and the cut were set on
the field setting's calibration runs of road seeds 5, 10 007 and 10 008 (population seeds 7 and 8),
not on a reported seed.

What it cannot correct: a shape outside these parameters (two zones, a bearing's own stiffness, the
mesh), and the part of the calibration records that is not static (the truck's own dynamic load
and the bridge's vibration below the low-pass cut): on the field setting's truth with its shape
exactly in the model the residual is still 0.47 % (seed 7; 2.2 % at half the first frequency),
the floor every candidate is measured against; the residual says how much is left.
"""
from __future__ import annotations

import dataclasses
import itertools
import logging

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from ..bridge.cache import modal_model
from ..bridge.fe_beam import rotational_stiffness_for_moment_reduction
from ..bridge.plate import PlateSpec
from ..bridge.restraint import SoftenedZone
from ..errors import CaseError
from ..identification import Measurements, build_problem
from . import calibration as cal

log = logging.getLogger(__name__)

#: Largest moment share searched (r < 0.5 is the clamped limit).
MAX_REDUCTION = 0.45
#: The residual compares records and model low-passed at this fraction of the model's first frequency.
LOWPASS_FRACTION = 0.1
#: Tolerance of the search in r.
TOLERANCE = 0.002
#: The span is cut into this many equal segments, each partition in turn; one segment may get its own stiffness.
SEGMENT_PARTITIONS = (3, 4, 6)
#: Stiffness factors scanned for each candidate segment (then refined, within FACTOR_BOUNDS).
FACTOR_GRID = (0.5, 0.6, 0.7, 0.8, 0.9, 1.15, 1.3, 1.5)
FACTOR_BOUNDS = (0.3, 2.0)
#: A segment is kept only if it lowers the support-only residual by at least this share of it.
MIN_GAIN = 0.05


def flexural_rigidity(spec) -> float:
    """EI of a beam (N·m²) or D = E h³ / (12 (1 − ν²)) of a plate (N·m per m)."""
    if isinstance(spec, PlateSpec):
        return spec.elastic_modulus_pa * spec.thickness_m ** 3 / (12.0 * (1.0 - spec.poisson_ratio ** 2))
    if hasattr(spec, "flexural_rigidity_nm2"):
        return float(spec.flexural_rigidity_nm2)
    raise CaseError("identification.model.calibration.update", f"no support stiffness to update on a "
                    f"{type(spec).__name__}: a plate or a beam is needed")


def _residual(spec, stations, settings, runs, f_cut_hz: float, cache_dir) -> tuple[float, float]:
    """(stiffness factor, residual %) of the best-scaled static response of ``spec``'s model."""
    model = modal_model(spec, cache_dir=cache_dir)
    by_name = {s.name: s for s in stations}
    used = [by_name[n] for n in settings.stations]
    static = dataclasses.replace(settings, inertia="none")
    measured, predicted = [], []
    for run in runs:
        meas = Measurements(time_s=run.time_s, responses={n: run.records[:, j] for j, n in enumerate(settings.stations)})
        problem = build_problem(model, used, meas, run.paths, static)
        pred = np.einsum("tsa,a->ts", problem.H, run.static_loads_n) * problem.h_scale
        dt = float(np.mean(np.diff(run.time_s)))
        measured.append(cal.lowpass(run.records, dt, f_cut_hz))
        predicted.append(cal.lowpass(pred, dt, f_cut_hz))
    fit = cal.fit_scale(np.concatenate(measured), np.concatenate(predicted))
    return 1.0 / fit.scale, fit.residual_percent


@dataclasses.dataclass(frozen=True)
class SupportUpdate:
    """The support stiffness (and stiffness segment) found.

    Attributes
    ----------
    spec : bridge spec
        The model's spec with ``support_rotational_stiffness`` (and ``softened_zone``) set.
    moment_reduction : float
        The parameter ``r`` found (the equivalent beam's share of the mid-span moment taken by the ends).
    rotational_stiffness : float
        ``k_r`` (N·m/rad, per metre of edge for a plate).
    residual_percent, residual_before_percent : float
        The static fit's residual of the updated model and of the model's own supports.
    evaluations : int
    segment : SoftenedZone or None
        The segment of the span with its own stiffness factor, None when none lowered the residual enough.
    residual_supports_percent : float
        The residual with the support stiffness alone (before the segment search).
    """

    spec: object
    moment_reduction: float
    rotational_stiffness: float
    residual_percent: float
    residual_before_percent: float
    evaluations: int
    segment: SoftenedZone | None = None
    residual_supports_percent: float | None = None

    def to_dict(self) -> dict:
        seg = self.segment
        return {"parameter": "support_rotational_stiffness" + ("" if seg is None else " and a stiffness segment"),
                "moment_reduction": self.moment_reduction,
                "support_rotational_stiffness": self.rotational_stiffness, "residual_percent": self.residual_percent,
                "residual_before_percent": self.residual_before_percent,
                "residual_supports_percent": self.residual_supports_percent,
                "segment": None if seg is None else {"start_m": seg.start_m, "end_m": seg.end_m, "factor": seg.factor},
                "evaluations": self.evaluations}


def _search_r(objective) -> float:
    """The r minimising ``objective``: a coarse scan (the residual need not be unimodal), then refined."""
    grid = np.linspace(0.0, MAX_REDUCTION, 10)
    scores = [objective(r) for r in grid]
    j = int(np.argmin(scores))
    lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
    res = minimize_scalar(objective, bounds=(lo, hi), method="bounded", options={"xatol": TOLERANCE})
    return float(res.x) if res.fun <= scores[j] else float(grid[j])


def candidate_segments(length_m: float) -> list[tuple[float, float]]:
    """The segments of :data:`SEGMENT_PARTITIONS` (start, end), m."""
    out = []
    for n in SEGMENT_PARTITIONS:
        edges = np.linspace(0.0, length_m, n + 1)
        out += [(round(float(a), 9), round(float(b), 9)) for a, b in itertools.pairwise(edges)]
    return out


def update_support(spec, stations, settings, runs, cache_dir=None, segments: bool = True) -> SupportUpdate:
    """The model spec whose rotational end restraint (and, with ``segments``, one segment's stiffness)
    best explains the calibration runs (module docstring).

    Parameters
    ----------
    spec : PlateSpec or BeamSpec
        The identification model's spec (its own supports and softened zone are replaced).
    stations, settings, runs
        As :func:`~core.field.model.calibrate`.
    segments : bool
        Search a stiffness segment after the supports (default).
    """
    if not runs:
        raise CaseError("identification.model.calibration.vehicles", "at least one calibration vehicle is needed")
    rigidity = flexural_rigidity(spec)
    length = float(spec.length_m)
    f_cut = LOWPASS_FRACTION * float(modal_model(spec, cache_dir=cache_dir).frequencies_hz[0])
    cache: dict[tuple, float] = {}

    def candidate(r: float, zone: SoftenedZone | None):
        k = rotational_stiffness_for_moment_reduction(float(np.clip(r, 0.0, MAX_REDUCTION)), rigidity, length)
        return dataclasses.replace(spec, support_rotational_stiffness=k, softened_zone=zone), k

    def objective(r: float, zone: SoftenedZone | None = None) -> float:
        r = float(np.clip(r, 0.0, MAX_REDUCTION))
        key = (r, zone)
        if key not in cache:
            # candidates with a segment stay in memory: they are many, and only the one kept is used again
            cache[key] = _residual(candidate(r, zone)[0], stations, settings, runs, f_cut,
                                   cache_dir if zone is None else False)[1]
        return cache[key]

    before = objective(0.0)
    r = _search_r(objective)
    supports_only = objective(r)
    zone = None
    if segments:
        zone, r = _search_segment(objective, r, supports_only, length)
    new_spec, k = candidate(r, zone)
    after = objective(r, zone)
    log.info("support update: r = %.3f (k_r = %.4g), segment %s, residual %.2f %% (supports only %.2f %%, pinned "
             "%.2f %%)", r, k, zone, after, supports_only, before)
    return SupportUpdate(spec=new_spec, moment_reduction=r, rotational_stiffness=k, residual_percent=after,
                         residual_before_percent=before, evaluations=len(cache), segment=zone,
                         residual_supports_percent=supports_only)


def _search_segment(objective, r0: float, base: float, length_m: float) -> tuple[SoftenedZone | None, float]:
    """The candidate segment and factor (scanned at ``r0``, then refined with r) that lower the residual
    ``base`` by at least :data:`MIN_GAIN` of it, and the r that goes with it; ``(None, r0)`` if none does."""
    lo_f, hi_f = FACTOR_BOUNDS
    best = (base, None, 1.0)
    for a, b in candidate_segments(length_m):
        for f in FACTOR_GRID:
            score = objective(r0, SoftenedZone(a, b, f))
            if score < best[0]:
                best = (score, (a, b), f)
    if best[1] is None:
        return None, r0
    a, b = best[1]

    def fun(p):
        return objective(float(p[0]), SoftenedZone(a, b, float(np.exp(np.clip(p[1], np.log(lo_f), np.log(hi_f))))))

    start = np.array([r0, np.log(best[2])])
    simplex = np.array([start, start + [0.03, 0.0], start + [0.0, 0.1]])
    res = minimize(fun, start, method="Nelder-Mead",
                   options={"initial_simplex": simplex, "xatol": TOLERANCE, "fatol": 1e-3, "maxfev": 60})
    r, f = (float(np.clip(res.x[0], 0.0, MAX_REDUCTION)), float(np.exp(np.clip(res.x[1], np.log(lo_f), np.log(hi_f))))) \
        if res.fun < best[0] else (r0, best[2])
    if objective(r, SoftenedZone(a, b, f)) > (1.0 - MIN_GAIN) * base:
        return None, r0
    return SoftenedZone(a, b, f), r
