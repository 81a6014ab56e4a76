"""Model updating with the supports' rotational stiffness as a parameter: a calibration that corrects shape.

:func:`~core.field.model.calibrate` scales the model (stiffness, mass, damping): it puts the gross
weight right but cannot change the shape of the influence surfaces, and a bridge whose supports are
partly fixed has a different shape (shorter, more peaked lines; other mode shapes). Calibrating the
influence lines alone (the matrix method) corrects the shape along the calibrated lane but gives no
modes, hence no inertia term, and only one line per lane and station. Here the model keeps its
modes: the one parameter the nominal model lacks, the rotational stiffness ``k_r`` of both
supported edges (:mod:`core.bridge.restraint`), is found by minimising the calibration's residual,
the misfit of the low-passed calibration records by the model's best-scaled static response to the
weighed truck. The parameter searched is the end restraint's share ``r`` of a central load's
mid-span moment on the equivalent beam (:func:`~core.bridge.fe_beam.rotational_stiffness_for_moment_reduction`,
``0 ≤ r ≤`` :data:`MAX_REDUCTION`), bounded and of the order of one, by a bounded scalar search
(golden section with parabolic steps, to :data:`TOLERANCE` in ``r``); the other factors then come from
:func:`~core.field.model.calibrate` on the updated model.

What it cannot correct: any other shape error (a softened zone, a bearing's own stiffness, the
mesh); its residual says how much is left.
"""
from __future__ import annotations

import dataclasses
import logging

import numpy as np
from scipy.optimize import minimize_scalar

from ..bridge.cache import modal_model
from ..bridge.fe_beam import rotational_stiffness_for_moment_reduction
from ..bridge.plate import PlateSpec
from ..errors import CaseError
from ..identification import Measurements, build_problem
from . import calibration as cal

log = logging.getLogger(__name__)

#: Largest moment share searched (r < 0.5 is the clamped limit).
MAX_REDUCTION = 0.45
#: Tolerance of the search in r.
TOLERANCE = 0.002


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
        measured.append(cal.lowpass(run.records, dt, 0.5 * f_cut_hz))
        predicted.append(cal.lowpass(pred, dt, 0.5 * f_cut_hz))
    fit = cal.fit_scale(np.concatenate(measured), np.concatenate(predicted))
    return 1.0 / fit.scale, fit.residual_percent


@dataclasses.dataclass(frozen=True)
class SupportUpdate:
    """The support stiffness found.

    Attributes
    ----------
    spec : bridge spec
        The model's spec with ``support_rotational_stiffness`` set.
    moment_reduction : float
        The parameter ``r`` found (the equivalent beam's share of the mid-span moment taken by the ends).
    rotational_stiffness : float
        ``k_r`` (N·m/rad, per metre of edge for a plate).
    residual_percent, residual_before_percent : float
        The static fit's residual with ``k_r`` and with the model's own supports.
    evaluations : int
    """

    spec: object
    moment_reduction: float
    rotational_stiffness: float
    residual_percent: float
    residual_before_percent: float
    evaluations: int

    def to_dict(self) -> dict:
        return {"parameter": "support_rotational_stiffness", "moment_reduction": self.moment_reduction,
                "support_rotational_stiffness": self.rotational_stiffness, "residual_percent": self.residual_percent,
                "residual_before_percent": self.residual_before_percent, "evaluations": self.evaluations}


def update_support(spec, stations, settings, runs, cache_dir=None) -> SupportUpdate:
    """The model spec whose rotational end restraint best explains the calibration runs (module docstring).

    Parameters
    ----------
    spec : PlateSpec or BeamSpec
        The identification model's spec (its own supports are replaced).
    stations, settings, runs
        As :func:`~core.field.model.calibrate`.
    """
    if not runs:
        raise CaseError("identification.model.calibration.vehicles", "at least one calibration vehicle is needed")
    rigidity = flexural_rigidity(spec)
    length = float(spec.length_m)
    f_cut = float(modal_model(spec, cache_dir=cache_dir).frequencies_hz[0])
    cache: dict[float, float] = {}

    def objective(r: float) -> float:
        r = float(np.clip(r, 0.0, MAX_REDUCTION))
        if r not in cache:
            k = rotational_stiffness_for_moment_reduction(r, rigidity, length)
            cache[r] = _residual(dataclasses.replace(spec, support_rotational_stiffness=k), stations, settings, runs,
                                 f_cut, cache_dir)[1]
        return cache[r]

    before = objective(0.0)
    # a coarse scan first (the residual need not be unimodal over the whole range), then refined
    grid = np.linspace(0.0, MAX_REDUCTION, 10)
    scores = [objective(r) for r in grid]
    j = int(np.argmin(scores))
    lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
    res = minimize_scalar(objective, bounds=(lo, hi), method="bounded", options={"xatol": TOLERANCE})
    r = float(res.x) if res.fun <= scores[j] else float(grid[j])
    k = rotational_stiffness_for_moment_reduction(r, rigidity, length)
    log.info("support update: r = %.3f (k_r = %.4g), residual %.2f %% (pinned %.2f %%)", r, k, objective(r), before)
    return SupportUpdate(spec=dataclasses.replace(spec, support_rotational_stiffness=k), moment_reduction=r,
                         rotational_stiffness=k, residual_percent=objective(r), residual_before_percent=before,
                         evaluations=len(cache))
