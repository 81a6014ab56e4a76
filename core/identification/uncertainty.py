"""95 % bands on identified time-varying axle forces (and on the total force of each axle group).

What a band is made of (docs/method.md, "Bands on the identified forces"):

* **whole crossing** (``"crossing"``): the Bayesian reading of its regularised least squares. The
  records, each row divided by the noise level the records show (:func:`~core.identification.crossing.
  local_noise_std`), are Gaussian about ``A f``; the smoothness, static and group-sharing penalties are a
  Gaussian prior on the loads. The posterior covariance is then ``N⁻¹ s²`` with ``N = AᵀA + αDᵀD + βI +
  sharing`` the normal matrix at the α chosen, and ``s² = |A f − b|² / (m − trace(A N⁻¹ Aᵀ))`` the
  residual's variance per degree of freedom (≈ 1 when the noise estimate is right and the model fits;
  larger when the records show a misfit). Only the entries of ``N⁻¹`` inside the band of ``N`` are
  needed (the variances and the covariances of the axles of one step), and they come from the banded
  Cholesky factor (:func:`core.identification._kernels.banded_inverse_band`, as the exact GCV trace).
* **per step** (``"paper"``): the covariance of each step's Tikhonov estimate under the records'
  noise, ``M Hᵀ Σ H M`` with ``M = (HᵀH + λI)⁻¹`` and ``Σ`` the per-sample noise level of each channel
  (the same estimate, floored at :data:`~core.identification.crossing.NOISE_FLOOR` of the record's spread),
  plus the square of the estimate's shrinkage towards zero, ``λ M F̄`` at each axle's load level ``F̄``.
* **constant loads** (``"moses"``) identify no time-varying force: no band.

To that the result adds a stated relative **model uncertainty** ``u`` (the calibration's fit residual):
``(u · F)²`` in each variance. A regularised estimate is biased towards its prior (smooth loads, the
static weight); the posterior band covers that bias only as far as the truth looks like a draw from the
prior. On trucks it is not (their axle hop and body bounce are cut by the smoothing), so the
whole-crossing bands add a bias term of the size of the dynamics identified, ``(κ · d)²``
(:data:`CROSSING_BIAS_SCALE`, tuned on population seed 7). tests/core/test_force_bands.py checks the
posterior's coverage on a constructed case whose truth is smooth and noise known.
"""
from __future__ import annotations

import numpy as np

from . import _kernels
from .crossing import NOISE_FLOOR, local_noise_std
from .inputs import Problem
from .per_step import step_systems

__all__ = ["CROSSING_BIAS_SCALE", "Z95", "LazyCovariance", "band_std", "bias_scale", "crossing_covariance",
           "force_covariance", "groups_of", "per_step_covariance"]

#: The two-sided 95 % quantile of the standard normal distribution.
Z95 = 1.959963984540054


class LazyCovariance:
    """The per-step covariance of the identified forces, ``(n_t, n_a, n_a)`` in N² (NaN where an axle
    is off the span; :func:`force_covariance`), computed on first call and kept: a caller that never
    asks (the traffic weighing, a calibration run) does not pay for it. Plain data, so it pickles."""

    def __init__(self, method: str, problem: Problem, solution):
        self._args: tuple | None = (method, problem, solution)
        self._value: np.ndarray | None = None

    def __call__(self) -> np.ndarray | None:
        if self._args is not None:
            self._value, self._args = force_covariance(*self._args), None  # let go of the factor it needed
        return self._value


def groups_of(problem: Problem) -> list[list[int]]:
    """The axle groups of more than one axle (tandems, tridems): chains of the problem's group pairs."""
    groups: list[list[int]] = []
    for a, b in problem.group_pairs:
        if groups and groups[-1][-1] == a:
            groups[-1].append(b)
        else:
            groups.append([a, b])
    return groups


def _record_noise(R: np.ndarray) -> np.ndarray:
    """Noise level per sample and channel, as the whole-crossing method weights its rows."""
    return np.maximum(local_noise_std(R), NOISE_FLOOR * np.std(R, axis=0)[None, :])


def per_step_covariance(problem: Problem, lam: float, forces_n: np.ndarray) -> np.ndarray:
    """Covariance ``M Hᵀ Σ H M`` of the per-step Tikhonov loads (:func:`~core.identification.per_step.
    solve_per_step`) under the records' noise, plus the square of their shrinkage ``λ M F̄`` (``F̄`` each
    axle's load level, :func:`_load_level`: where the influence vanishes, near a support, the estimate
    goes to 0 with almost no variance, and this bias is what the band must hold), (n_t, n_a, n_a) in N²;
    NaN off the span and at steps whose system is singular."""
    n_t, _, n_a = problem.H.shape
    level = _load_level(problem, forces_n)
    var = _record_noise(problem.R) ** 2  # (n_t, n_s), scaled units like R
    C = np.full((n_t, n_a, n_a), np.nan)
    for steps, cols, Hp, HtH in step_systems(problem, lam):
        ok = np.abs(np.linalg.det(HtH)) > 1e-300
        M = np.linalg.inv(HtH[ok])
        S = np.einsum("kst,ks,ksu->ktu", Hp[ok], var[steps[ok]], Hp[ok])
        bias = lam * (M @ level[cols])  # −λ M F: the shrinkage towards 0, at the loads' own level
        block = np.full((steps.size, cols.size, cols.size), np.nan)
        block[ok] = M @ S @ M + bias[:, :, None] * bias[:, None, :]
        C[np.ix_(steps, cols, cols)] = block
    return C


def _load_level(problem: Problem, F: np.ndarray) -> np.ndarray:
    """Each axle's load level (N): the median of its per-step loads where its influence is at least
    half the peak (well measured, the shrinkage small there); 0 for an axle never measured so."""
    level = np.zeros(F.shape[1])
    for a in range(F.shape[1]):
        strong = problem.on[:, a] & (np.max(np.abs(problem.H[:, :, a]), axis=1) >= 0.5) & np.isfinite(F[:, a])
        if strong.any():
            level[a] = float(np.median(F[strong, a]))
    return level


def crossing_covariance(state) -> np.ndarray:
    """Posterior covariance of the whole-crossing loads, (n_t, n_a, n_a) in N², from the solve's state
    (:class:`~core.identification.crossing.CrossingPosterior`: its normal equations, α, β, solution,
    unknown numbering and load unit)."""
    normal, index = state.normal, state.index
    cb = normal._factor(state.alpha, state.beta)
    n, kd = normal.n, normal.band
    zr = np.zeros((n, kd + 1))
    _kernels.banded_inverse_band(cb, zr)
    A, b = normal.sys.A, normal.sys.b
    m = A.indptr.size - 1
    rows = np.repeat(np.arange(m), np.diff(A.indptr))
    r2 = float(np.sum((np.bincount(rows, weights=A.data * state.f[A.indices], minlength=m) - b) ** 2))
    trace = 0.0
    for i, j, v in normal.sys.pairs:  # trace(N⁻¹ AᵀA) from AᵀA's upper triangle
        trace += float(np.sum(v * zr[i, j - i] * np.where(i == j, 1.0, 2.0)))
    s2 = r2 / max(m - trace, 1.0)
    n_t, n_a = index.shape
    C = np.full((n_t, n_a, n_a), np.nan)
    for a in range(n_a):
        for c in range(a, n_a):
            both = (index[:, a] >= 0) & (index[:, c] >= 0)
            i, j = index[both, a], index[both, c]
            lo, hi = np.minimum(i, j), np.maximum(i, j)
            C[both, a, c] = C[both, c, a] = zr[lo, hi - lo] * s2 * state.ref**2
    return C


def force_covariance(method: str, problem: Problem, solution) -> np.ndarray | None:
    """The covariance of a strategy's identified forces (see the module's text), None for a method
    that identifies no time-varying force."""
    state = getattr(solution, "posterior", None)
    if state is not None:
        return crossing_covariance(state)
    if method == "paper":
        return per_step_covariance(problem, float(solution.regularization.value), solution.forces_n)
    return None


#: The whole-crossing bands' regularisation-bias term: ``(κ · d)²`` is added to each variance, ``d`` the
#: standard deviation over the span of the identified force itself (an axle's; a group's total), ``κ``
#: these (axle, group total). The posterior alone covered 58 % of the axles' samples and 45 % of the
#: group totals' (realistic setting, population seed 7, 20 trucks; 45 / 40 % in the field setting with
#: the supports updated): the smoothness prior cuts the loads' dynamics above its bandwidth, and those
#: errors are of the size of the dynamics identified (their RMS 0.7–1.0 × d on seed 7's trucks). Chosen
#: on the same two runs (with the calibration residual as model uncertainty) for 95 %: axles 0.75
#: (95.4 / 94.8 % of samples), group totals 0.30 (95.4 / 95.1 %); not tuned on any reported seed.
CROSSING_BIAS_SCALE = (0.75, 0.30)


def bias_scale(method: str) -> tuple[float, float]:
    """The regularisation-bias term's scales (axle, group total) of a method's bands (0 where none)."""
    return CROSSING_BIAS_SCALE if method == "crossing" else (0.0, 0.0)


def _spread(F: np.ndarray) -> float:
    """Standard deviation of a force over the steps it is identified (0 when none)."""
    v = F[np.isfinite(F)]
    return float(np.std(v)) if v.size else 0.0


def band_std(covariance: np.ndarray, forces_n: np.ndarray, groups, model_uncertainty: float = 0.0,
             bias: tuple[float, float] = (0.0, 0.0)):
    """Standard deviations (N) of each axle's force and of each group's total force, with the relative
    model uncertainty ``u`` added as ``(u · F)²`` and the bias term ``(κ · d)²`` (``bias`` the κ of axles
    and of group totals, :data:`CROSSING_BIAS_SCALE`): ``(axle (n_t, n_a), group list of (n_t,))``; NaN
    where a force is not identified (a group's where any of its axles is off the span)."""
    u2 = float(model_uncertainty) ** 2
    F = np.asarray(forces_n, dtype=float)
    spread = np.array([_spread(F[:, a]) for a in range(F.shape[1])])
    var = np.diagonal(covariance, axis1=1, axis2=2) + u2 * F**2 + (bias[0] * spread[None, :]) ** 2
    totals = []
    for g in groups:
        total = np.sum(F[:, g], axis=1)
        extra = u2 * total**2 + (bias[1] * _spread(total)) ** 2
        totals.append(np.sqrt(np.clip(covariance[:, g][:, :, g].sum(axis=(1, 2)) + extra, 0.0, None)))
    return np.sqrt(np.clip(var, 0.0, None)), totals
