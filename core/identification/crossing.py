"""The whole crossing at once (this project's method): smooth in time, anchored to static weights.

All load histories are the unknowns of one sparse least-squares problem, regularised in time by a
second-difference (smoothness) penalty of weight α and by a weak prior pulling each axle towards its
static weight, which is itself estimated from the same measurements (:mod:`~core.identification.moses`).
Near the supports the influence values, hence the data, vanish; a per-step solution then amplifies
noise without bound (the paper's conclusion 5), whereas here the smoothness couples those instants to
their well-measured neighbours and the prior takes over where there is no information at all. α is
chosen by generalised cross-validation (GCV) unless given, so clean data gets almost no smoothing and
noisy data more. α is dimensionless: loads are in units of the mean static weight and every record
row is divided by its channel's estimated noise level.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np
from numpy.linalg import LinAlgError

from . import _kernels
from .moses import static_weights
from .per_step import lcurve_corner, solve_per_step
from .inputs import Problem
from .registry import Solution, Strategy, register

__all__ = ["NOISE_FLOOR", "PRIOR_SCALE", "CrossingPosterior", "CrossingSolution", "WholeCrossing", "local_noise_std",
           "noise_std"]

logger = logging.getLogger(__name__)


@register
class WholeCrossing(Strategy):
    name = "crossing"
    summary = "whole crossing at once, smoothed in time"
    needs_determined = True
    gives_static_weights = True
    regularization_meaning = ("α, the weight of the loads' second differences in time (loads in units of the mean "
                              "static weight, records divided by their noise level)")

    def solve(self, problem: Problem, settings) -> Solution:
        W = static_weights(problem)
        # Unknowns in units of the mean static weight keep the weights dimensionless.
        ref = float(np.mean(np.abs(W))) or 1.0
        scaled = replace(problem, R=problem.R / ref)
        F, alpha, posterior = _crossing(scaled, W / ref, settings.regularization,
                                        getattr(settings, "load_prior", None))
        return CrossingSolution(forces_n=F * ref, static_weights_n=W,
                                regularization=self.regularization(alpha, settings.regularization),
                                posterior=replace(posterior, ref=ref))


@dataclass(frozen=True)
class CrossingPosterior:
    """What the forces' 95 % bands need of a solve (:mod:`core.identification.uncertainty`): the normal
    equations, the α and β used, the solution ``f`` (unknowns, in units of ``ref`` N), their numbering."""

    normal: object
    alpha: float
    beta: float
    f: np.ndarray
    index: np.ndarray
    ref: float = 1.0


@dataclass(frozen=True)
class CrossingSolution(Solution):
    """The whole-crossing solution with the state its bands are computed from when asked."""

    posterior: CrossingPosterior | None = None


@dataclass(frozen=True)
class _Rows:
    """Sparse rows in CSR arrays (the residual kernel reads them directly)."""

    indptr: np.ndarray
    indices: np.ndarray
    data: np.ndarray
    n_cols: int

    def transpose_times(self, v: np.ndarray) -> np.ndarray:
        """``Mᵀ v`` for ``v`` (n_rows,) or (n_rows, k), each entry summed in row order."""
        rows = np.repeat(np.arange(self.indptr.size - 1), np.diff(self.indptr))
        if v.ndim == 1:
            return np.bincount(self.indices, weights=self.data * v[rows], minlength=self.n_cols)
        return np.stack([self.transpose_times(v[:, c]) for c in range(v.shape[1])], axis=1)


@dataclass(frozen=True)
class _Crossing:
    A: _Rows  # data rows → unknowns
    b: np.ndarray
    D: _Rows  # smoothness rows
    prior: np.ndarray  # prior value of every unknown
    index: np.ndarray  # (n_t, n_a) unknown index or −1
    pairs: tuple  # ((i, j, value), ...) of AᵀA's upper triangle, per step: arrays, see _crossing_system
    smooth: tuple  # the same for DᵀD


def _crossing_system(problem: Problem, weights: np.ndarray) -> _Crossing:
    """Rows of the data and smoothness terms, and the upper triangles of their normal matrices.

    Unknowns are numbered time-major (every axle on the span at step 0, then step 1, ...). A data
    row per (step, station) holds the influence values of the axles on the span then; a smoothness
    row per axle and consecutive triple of its unknowns holds (1, −2, 1). Built with array
    operations (no general sparse matrix): ``AᵀA`` couples only the axles of one step, ``DᵀD``
    one axle's unknowns up to two steps apart, which is what makes the normal matrix banded.
    """
    H, on = problem.H, problem.on
    n_t, n_s, n_a = H.shape
    index = np.full((n_t, n_a), -1)
    n = int(on.sum())
    index[on] = np.arange(n)
    k = on.sum(axis=1)
    steps = np.flatnonzero(k > 0)
    mask = np.broadcast_to(on[:, None, :], H.shape)  # rows (step, station), axles in order within
    A = _Rows(np.concatenate([[0], np.cumsum(np.repeat(k[steps], n_s))]),
              np.broadcast_to(index[:, None, :], H.shape)[mask], H[mask], n)
    # AᵀA: Σ_s H[t, s, a] H[t, s, b] for the axles a ≤ b on the span at step t, summed over s in order
    gram = np.zeros((n_t, n_a, n_a))
    for st in range(n_s):
        gram += H[:, st, :, None] * H[:, st, None, :]
    pairs = []
    for a in range(n_a):
        for b in range(a, n_a):
            both = on[:, a] & on[:, b]
            pairs.append((index[both, a], index[both, b], gram[both, a, b]))
    smooth, d_indices, prior = [], [], np.zeros(n)
    d_weights = np.array([1.0, -2.0, 1.0])
    for a in range(n_a):
        idx = index[on[:, a], a]
        prior[idx] = weights[a]
        if idx.size < 3:
            continue
        triples = np.stack([idx[:-2], idx[1:-1], idx[2:]], axis=1)  # one smoothness row each
        d_indices.append(triples.ravel())
        for p in range(3):
            for q in range(p, 3):
                smooth.append((triples[:, p], triples[:, q], np.full(triples.shape[0], d_weights[p] * d_weights[q])))
    d_idx = np.concatenate(d_indices) if d_indices else np.zeros(0, dtype=np.int64)
    D = _Rows(np.arange(0, d_idx.size + 1, 3), d_idx, np.tile(d_weights, d_idx.size // 3), n)
    return _Crossing(A=A, b=problem.R[steps].reshape(-1), D=D, prior=prior, index=index, pairs=tuple(pairs),
                     smooth=tuple(smooth))


def _banded(entries, band: int, n: int) -> np.ndarray:
    """Upper banded storage (LAPACK's: ``ab[band + i − j, j] = M[i, j]``) of the symmetric matrix
    whose upper-triangle entries ``(i, j, value)`` are given (repeats summed in the order given)."""
    if not entries:
        return np.zeros((band + 1, n))
    i = np.concatenate([e[0] for e in entries])
    j = np.concatenate([e[1] for e in entries])
    v = np.concatenate([e[2] for e in entries])
    flat = (band - (j - i)) * n + j
    return np.bincount(flat, weights=v, minlength=(band + 1) * n).reshape(band + 1, n)


class _Normal:
    """The normal equations of a crossing problem, factored quickly for any α.

    Unknowns are numbered time-major, so ``AᵀA`` (one block per step) and ``DᵀD`` (neighbours
    two steps apart) are banded with a bandwidth of about twice the number of axles: a banded
    Cholesky factorisation costs O(n) per α, and so does the exact GCV trace: every data row holds
    the axles of one step, whose unknowns ``AᵀA`` itself couples, so each row's
    ``aᵣᵀ N⁻¹ aᵣ`` needs only the entries of ``N⁻¹`` inside the band.
    """

    def __init__(self, sys_: _Crossing, shared: tuple = ()):
        self.sys = sys_
        n = sys_.A.n_cols
        data = list(sys_.pairs) + list(shared)  # the group-sharing prior is α-independent: with AᵀA
        offsets = [e[1] - e[0] for e in data + list(sys_.smooth) if e[0].size]
        self.band = int(max((int(np.max(o)) for o in offsets), default=0))
        self._ab_data = _banded(data, self.band, n)
        self._ab_smooth = _banded(list(sys_.smooth), self.band, n)
        self.Atb = sys_.A.transpose_times(sys_.b)
        self.n = n
        self.rows_outside_band = _rows_outside_band(sys_.A, self.band)
        if self.rows_outside_band:  # not built by _crossing_system: each such row costs a banded solve
            logger.warning("%d data rows span more than the normal matrix's band (%d): their terms of the GCV "
                           "trace are solved for one by one", self.rows_outside_band, self.band)
        self.solved: dict = {}  # (α, β) → f of the scores computed

    def _factor(self, alpha: float, beta: float) -> np.ndarray:
        ab = self._ab_data + alpha * self._ab_smooth
        ab[self.band] += beta
        # Compiled banded Cholesky (LAPACK's dpbtf2 arithmetic): with a band of a few diagonals the
        # library's per-row calls cost several times the factorisation itself.
        info = _kernels.banded_cholesky(ab)
        if info:
            raise LinAlgError(f"{info}-th leading minor not positive definite")
        return ab

    def solve(self, alpha: float, beta: float) -> np.ndarray:
        """Minimiser of ``|A f − b|² + α|D f|² + β|f − prior|²`` (a given α; a searched one keeps
        the ``f`` its :meth:`scores` computed)."""
        cb = self._factor(alpha, beta)
        rhs = (self.Atb + beta * self.sys.prior)[:, None]
        _kernels.banded_cholesky_solve(cb, rhs)
        return rhs[:, 0]

    def scores(self, alpha: float, beta: float, want_trace: bool = False):
        """``|A f − b|²``, ``|D f|²`` and (on request) the exact ``trace(A N⁻¹ Aᵀ)`` of :meth:`solve`'s
        ``f``, in one compiled pass (:func:`core.identification._kernels.smoothed_solution_scores`)."""
        A, D = self.sys.A, self.sys.D
        f = np.empty(self.n)
        info, r2, d2, trace, _ = _kernels.smoothed_solution_scores(
            self._ab_data, self._ab_smooth, float(alpha), float(beta), self.Atb + beta * self.sys.prior,
            bool(want_trace), A.indptr, A.indices, A.data, self.sys.b, D.indptr, D.indices, D.data, f)
        if info:
            raise LinAlgError(f"{info}-th leading minor not positive definite")
        self.solved[float(alpha), float(beta)] = f  # the same numbers solve() gives
        return r2, d2, (trace if want_trace else None)


def _rows_outside_band(rows: _Rows, band: int) -> int:
    """How many rows have non-zeros more than ``band`` columns apart."""
    counts = np.diff(rows.indptr)
    if not np.any(counts):
        return 0
    starts = rows.indptr[:-1][counts > 0]
    spread = np.maximum.reduceat(rows.indices, starts) - np.minimum.reduceat(rows.indices, starts)
    return int(np.count_nonzero(spread > band))


def noise_std(records: np.ndarray) -> np.ndarray:
    """Robust estimate of white measurement noise per channel, from second differences.

    For white noise of standard deviation σ the second difference has variance 6σ²; a smooth
    bridge response sampled at ~1 kHz contributes almost nothing to it. The median absolute
    deviation keeps the estimate insensitive to the response itself.

    Parameters
    ----------
    records : ndarray (n_t, n_channels)
    """
    d2 = np.diff(records, n=2, axis=0)
    mad = _column_median(np.abs(d2 - _column_median(d2)))
    return 1.4826 * mad / np.sqrt(6.0)


def _column_median(a: np.ndarray) -> np.ndarray:
    """``np.median(a, axis=0)``, the same numbers, from one partition of the rows of ``a.T`` (numpy's
    median partitions along the strided axis, several times slower on a record's columns)."""
    n = a.shape[0]
    if n == 0 or np.isnan(a).any():
        return np.median(a, axis=0)  # its empty and NaN conventions
    k = n // 2
    rows = np.ascontiguousarray(a.T)
    if n % 2:
        return np.partition(rows, k, axis=1)[:, k]
    part = np.partition(rows, [k - 1, k], axis=1)
    return (part[:, k - 1] + part[:, k]) / 2.0


def local_noise_std(records: np.ndarray, window: int = 101) -> np.ndarray:
    """Noise level per sample and channel, (n_t, n_channels): :func:`noise_std` in a sliding window.

    Noise that scales with the signal (the "proportional" model, or a sensor whose error grows
    with its reading) is then weighted correctly; for uniform noise it equals the global value
    up to sampling scatter.
    """
    d2 = np.diff(records, n=2, axis=0)
    d2 = np.concatenate([d2[:1], d2, d2[-1:]], axis=0)  # back to n_t rows
    size = min(window, d2.shape[0] | 1)
    local = np.empty_like(d2)
    _kernels.running_median(np.ascontiguousarray(np.abs(d2)), size, local)  # a median filter, ends 'nearest'
    # For zero-mean Gaussian d2, median |d2| = 0.6745 σ_d2 and σ_d2 = √6 σ.
    return local / (0.6745 * np.sqrt(6.0))


def _force_spread(problem: Problem, weights: np.ndarray) -> float:
    """Spread of the dynamic loads about the static prior, from a per-step solution mid-span.

    Used as the prior's standard deviation: measured where the influence values are large, so
    it reflects the loads rather than noise amplified near the supports.
    """
    F = solve_per_step(problem, 0.0)
    spreads = []
    for a in range(F.shape[1]):
        h = np.max(np.abs(problem.H[:, :, a]), axis=1)
        strong = problem.on[:, a] & (h >= 0.5)
        if strong.sum() > 10:
            spreads.append(np.std(F[strong, a] - weights[a]))
    return max(float(np.median(spreads)) if spreads else 0.2, 0.02)


#: The prior's standard deviation is ten times the loads' measured spread (weight 1/100): weak
#: enough not to bias the loads wherever the data or the smoothness carry information, it only
#: decides the loads where neither does (an axle right at a support). Measured on the paper's case
#: at 10 % noise (5 road seeds): mean error 2.5 % with weight 1, 1.4 % with 0.1, 1.3 % with 0.01
#: (measured when GCV used a six-probe estimate of its trace).
PRIOR_SCALE = 0.01
#: Smallest noise level assumed, relative to each record's standard deviation. Clean records still
#: carry model error (a sensor-estimated inertia term, a discretisation); without a floor GCV
#: would read them as noise-free and switch the smoothing off.
NOISE_FLOOR = 1e-2


#: Standard deviation of the load difference between two axles of a group, as a share of their mean
#: static weight, in the group-sharing prior (load-sharing suspensions keep the axles of a tandem or
#: tridem close; their individual loads are otherwise barely observable, their influence histories
#: being nearly the same). Chosen on population seed 7 (20 trucks) and the 3-axle truck on road seeds
#: 1–3: mean time-varying error 43.6 % without the prior, 13.0 % with 0.3, 13.3 % with 0.1; the
#: truck's tandem 4.3 / 3.2 % without, 3.4 / 2.6 % with 0.3 (realistic setting, after calibration; measured
#: when GCV used a six-probe estimate of its trace).
GROUP_SHARING_STD = 0.3


def _group_sharing(index: np.ndarray, pairs, weights: np.ndarray) -> tuple:
    """The normal-matrix entries ``(i, j, value)`` (upper triangle) of the rows ``(F_a − F_b) / σ_g``
    (target 0: the axles of a group share its load) at every step both axles of a group pair are
    on the span; loads in units of the mean static weight."""
    v = 1.0 / GROUP_SHARING_STD
    out = []
    for a, b in pairs:
        both = (index[:, a] >= 0) & (index[:, b] >= 0)
        ia, ib = index[both, a], index[both, b]  # ia < ib: one step, unknowns numbered by axle
        out += [(ia, ia, np.full(ia.size, v * v)), (ib, ib, np.full(ia.size, v * v)),
                (ia, ib, np.full(ia.size, v * -v))]
    return tuple(out)


def _downhill(score, n: int, start: int) -> int:
    """Index of a local minimum of ``score(i)`` over ``0..n-1``, walking downhill from ``start``
    (each index scored at most once; ties keep the lower index, as ``argmin`` does)."""
    seen: dict[int, float] = {}

    def value(i):
        if i not in seen:
            seen[i] = score(i)
        return seen[i]

    i = start
    while True:
        here = value(i)
        if i > 0 and value(i - 1) <= here:
            i -= 1
        elif i + 1 < n and value(i + 1) < here:
            i += 1
        else:
            return i


def _crossing(problem: Problem, weights: np.ndarray, reg, load_prior: float | None = None):
    """Whole-crossing solution in units of the reference load; returns (F, α, its CrossingPosterior).
    ``load_prior``: the prior's standard deviation (units of the reference load); None: the weak prior
    of :data:`PRIOR_SCALE`."""
    sigma = np.maximum(local_noise_std(problem.R), NOISE_FLOOR * np.std(problem.R, axis=0)[None, :])
    # Rows weighted by each channel's noise: the residual of the true loads is then ≈ unit white noise.
    weighted = replace(problem, H=problem.H / sigma[:, :, None], R=problem.R / sigma)
    sys_ = _crossing_system(weighted, weights)
    # Gaussian prior N(W, σ_p²) on every load: σ_p the given share, or ten times the measured spread
    beta = (1.0 / float(load_prior) ** 2 if load_prior is not None
            else PRIOR_SCALE / _force_spread(problem, weights) ** 2)
    m = sys_.A.indptr.size - 1  # data rows
    use_gcv = reg in ("auto", "gcv")
    normal = _Normal(sys_, _group_sharing(sys_.index, problem.group_pairs, weights))
    if isinstance(reg, (int, float)):
        alpha = float(reg)
    else:
        def evaluate(grid):
            scores, res2, dev2 = [], [], []
            for a in grid:
                r2, d2, tr = normal.scores(a, beta, want_trace=use_gcv)
                res2.append(r2)
                dev2.append(d2)
                if tr is not None:
                    scores.append(m * r2 / max(m - tr, 1.0) ** 2)
            return np.array(scores), np.array(res2), np.array(dev2)

        if use_gcv:
            seen: dict[float, float] = {}

            def gcv(a: float) -> float:
                if a not in seen:  # the fine walk starts where the coarse one ended
                    seen[a] = float(evaluate([a])[0][0])
                return seen[a]

            # GCV is smooth in log α: factors of 100 from 1e-8 to 1e16, then quarter decades around
            # the best of those, each walked downhill from its middle (α = 1e4, then the coarse
            # best): the grid's minimum wherever GCV has one valley, in about 8 evaluations instead
            # of 30. Where it has two, the walk keeps the one around the middle, which is where the
            # full scan found the minimum on every case measured: a second valley, when there is
            # one, is at the grid's small end (α ≤ 1e-2, almost no smoothing: GCV's known
            # undersmoothing minimum), never the lower one (docs/method.md).
            coarse = np.logspace(-8, 16, 13)
            best = float(coarse[_downhill(lambda i: gcv(float(coarse[i])), coarse.size, coarse.size // 2)])
            fine = best * np.logspace(-2, 2, 17)
            alpha = float(fine[_downhill(lambda i: gcv(float(fine[i])), fine.size, fine.size // 2)])
        else:
            grid = np.logspace(-8, 16, 49)
            _, res2, dev2 = evaluate(grid)
            alpha = float(lcurve_corner(grid, res2, dev2))
    f = normal.solved.get((float(alpha), float(beta)))
    if f is None:
        f = normal.solve(alpha, beta)
    F = np.full(sys_.index.shape, np.nan)
    F[sys_.index >= 0] = f[sys_.index[sys_.index >= 0]]
    return F, alpha, CrossingPosterior(normal, float(alpha), float(beta), f, sys_.index)


