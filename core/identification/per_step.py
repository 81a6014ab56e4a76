"""The paper's method (Deng & Cai 2010, eqs. 25–27): per-step Tikhonov least squares.

At each time step ``t`` the loads of the axles on the span solve
``F(t) = (H(t)ᵀH(t) + λI)⁻¹ H(t)ᵀR(t)``, one small system per step and one λ for the whole crossing,
chosen by generalised cross-validation (GCV) or the L-curve unless given. λ is dimensionless: the
influence values are scaled so that the largest is 1 (:class:`~core.identification.problem.Problem`),
so ``λ = 1e-3`` is "as strong as an influence value of ≈ 3 % of the peak".
"""
from __future__ import annotations

import numpy as np

from . import _kernels
from .inputs import Problem
from .registry import Solution, Strategy, register

__all__ = ["PerStepTikhonov", "choose_lambda_per_step", "lcurve_corner", "solve_per_step"]


@register
class PerStepTikhonov(Strategy):
    name = "paper"
    summary = "per-step Tikhonov (Deng & Cai eqs. 25–27)"
    needs_determined = True
    solves_each_step = True
    regularization_meaning = ("λ, the per-step Tikhonov weight added to HᵀH (influence values scaled to a peak "
                              "of 1)")

    def default_damping(self, settings) -> bool:
        return False  # the paper's eq. 23 neglects the bridge's damping forces

    def solve(self, problem: Problem, settings) -> Solution:
        reg = settings.regularization
        lam = float(reg) if isinstance(reg, (int, float)) else choose_lambda_per_step(problem, reg)
        return Solution(forces_n=solve_per_step(problem, lam), static_weights_n=None,
                        regularization=self.regularization(lam, reg))


def solve_per_step(problem: Problem, lam: float) -> np.ndarray:
    """The paper's per-step Tikhonov solution, (n_t, n_a) in scaled units (NaN off the deck)."""
    n_t, n_s, n_a = problem.H.shape
    F = np.full((n_t, n_a), np.nan)
    for steps, cols, Hp, HtH in step_systems(problem, lam):
        HtR = np.einsum("kst,ks->kt", Hp, problem.R[steps])
        F[np.ix_(steps, cols)] = _solve_stack(HtH, HtR)
    return F


def step_systems(problem: Problem, lam: float):
    """The per-step systems, grouped by which axles are on the span: ``(steps, cols, Hp, HtH)`` for each
    pattern with an axle on, ``Hp`` (k, n_s, m) the steps' influence values of the axles ``cols`` and
    ``HtH = HpᵀHp + λI`` (the solve's and the bands' common part, :mod:`core.identification.uncertainty`)."""
    patterns, inverse = _on_patterns(problem.on)
    for p, pattern in enumerate(patterns):
        steps = np.flatnonzero(inverse == p)
        cols = np.flatnonzero(pattern)
        if cols.size == 0:
            continue
        Hp = problem.H[steps][:, :, cols]  # (k, n_s, m)
        yield steps, cols, Hp, np.einsum("kst,ksu->ktu", Hp, Hp) + lam * np.eye(cols.size)


def _on_patterns(on: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of ``on`` (which axles are on the span) and each step's row index.

    Rows are coded as integers (one bit per axle) when they fit, which sorts far faster than
    ``np.unique(axis=0)`` on boolean rows; the groups are the same, only their order may differ.
    """
    n_t, n_a = on.shape
    if n_a > 62:
        patterns, inverse = np.unique(on, axis=0, return_inverse=True)
        return patterns, inverse.ravel()
    codes = on.astype(np.int64) @ (np.int64(1) << np.arange(n_a, dtype=np.int64))
    if n_a <= 16:  # few axles: count the codes instead of sorting them (same groups, same order)
        present = np.flatnonzero(np.bincount(codes, minlength=1 << n_a))
        lookup = np.zeros(1 << n_a, dtype=np.int64)
        lookup[present] = np.arange(present.size)
        patterns = ((present[:, None] >> np.arange(n_a)) & 1).astype(bool)
        return patterns, lookup[codes]
    _, first, inverse = np.unique(codes, return_index=True, return_inverse=True)
    return on[first], inverse.ravel()


def _solve_stack(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve a stack of small systems; singular ones (zero influence at a support) give 0."""
    out = np.zeros_like(b)
    if A.shape[-1] == 1:  # one axle: the 1×1 solve is the division LAPACK would do
        a = A[:, 0, 0]
        ok = np.abs(a) > 1e-300
        out[ok, 0] = b[ok, 0] / a[ok]
        return out
    det_ok = np.abs(np.linalg.det(A)) > 1e-300
    if det_ok.any():
        out[det_ok] = np.linalg.solve(A[det_ok], b[det_ok][..., None])[..., 0]
    return out


def _per_step_spectra(problem: Problem):
    """Singular values and projected data of every step, for GCV and the L-curve.

    Returns ``sv`` (n_t, k) and ``beta = Uᵀ R`` (n_t, k), ``k = min(n_s, n_a)``, and the part of
    ``|R|²`` outside every step's range. One station and one axle make each step's matrix a single
    number h, whose SVD is ``σ = |h|``, ``U = ±1`` (exactly what LAPACK returns; only β² is used,
    so the sign does not matter); otherwise each step's SVD is taken.
    """
    n_t, n_s, n_a = problem.H.shape
    Hm = problem.H * problem.on[:, None, :]
    if n_s == 1 and n_a == 1:
        sv = np.abs(Hm[:, 0, :])
        beta = problem.R.copy()
    else:
        U, sv, _ = np.linalg.svd(Hm, full_matrices=False)  # (n_t, n_s, k), (n_t, k)
        beta = np.einsum("tsk,ts->tk", U, problem.R)
    outside = np.sum(problem.R**2) - np.sum(beta**2)
    return sv, beta, max(outside, 0.0)


#: The λ searched by default: 79 values, six per decade, from 1e-12 to 10.
_LAMBDA_GRID = np.logspace(-12, 1, 79)
_LAMBDA_GRID.flags.writeable = False


def choose_lambda_per_step(problem: Problem, rule: str, grid: np.ndarray | None = None) -> float:
    """Pick the per-step Tikhonov weight by GCV or the L-curve (maximum curvature).

    For each λ of the grid, with filter factors ``f = σ²/(σ² + λ)`` (0 where σ = 0): residual
    ``Σ((1 − f)β)²`` plus the data outside every step's range, solution norm ``Σ(fβ/σ)²``, and the
    GCV function, all summed in one compiled pass per λ (:func:`core.identification._kernels.tikhonov_filter_sums`).
    """
    sv, beta, outside = _per_step_spectra(problem)
    grid = _LAMBDA_GRID if grid is None else np.asarray(grid, dtype=float)
    sv, b = sv.ravel(), beta.ravel()
    live = sv > 0  # σ = 0 (no axle on the deck): f = 0 for every λ, the component is pure residual
    outside += float(np.sum(b[~live] ** 2))
    sv, b = sv[live], np.ascontiguousarray(b[live], dtype=float)
    n_rows = problem.R.size  # every record sample; those with no axle on the deck are pure residual
    res, sol, fsum = np.empty(grid.size), np.empty(grid.size), np.empty(grid.size)
    _kernels.tikhonov_filter_sums(np.ascontiguousarray(sv**2), b, 1.0 / sv, np.ascontiguousarray(grid), res, sol,
                                  fsum)
    res += outside
    if rule in ("gcv", "auto"):
        gcv = res / np.maximum(n_rows - fsum, 1e-300) ** 2
        return float(grid[int(np.argmin(gcv))])
    return float(lcurve_corner(grid, res, sol))


#: Resolution of the L-curve, as a fraction of its extent: points closer than this to the last one kept
#: are the same point. A perturbation δ of the log norms changes the curvature through points ε apart
#: by about δ/ε²; round-off (δ ≈ 1e-12) at ε = 1e-4 of the extent stays far below the gaps between
#: the curvatures of distinct corners, while finer features are not corners anyone could see.
#: Chosen on presets at noise seeds 1–3 (robust there to relative perturbations up to 1e-7).
LCURVE_RESOLUTION = 1e-4
#: Curvatures closer than this to the largest, in units of 1/extent (a circle the size of the whole
#: curve), tie; the tie goes to the largest λ (more regularisation). Below it, no point bends: no corner.
LCURVE_TIE = 1e-6


def lcurve_corner(grid: np.ndarray, res2: np.ndarray, sol2: np.ndarray) -> float:
    """λ at the L-curve's corner: its point of largest curvature, log residual norm vs log solution norm.

    The curve is taken as the polyline of its grid points, thinned so that consecutive points are at
    least :data:`LCURVE_RESOLUTION` of the curve's extent apart (where λ is far below or above the
    spectrum both norms stop changing and their differences are round-off: a derivative there is
    noise divided by noise). The curvature at each inner point is that of the circle through it and
    its two neighbours (Menger curvature, signed so that the L's corner is positive), which needs no
    evenly spaced parameter. Near-ties (:data:`LCURVE_TIE`) go to the largest λ.

    Parameters
    ----------
    grid : ndarray
        The λ values (> 0), increasing.
    res2, sol2 : ndarray
        Squared residual norm and squared solution (semi)norm at each λ.

    Returns
    -------
    float
        A value of ``grid``; the middle one when the curve has no corner (fewer than three distinct
        points, or none that bends towards the origin).
    """
    grid = np.asarray(grid, dtype=float)
    rho = 0.5 * np.log(np.maximum(np.asarray(res2, dtype=float), 1e-300))
    eta = 0.5 * np.log(np.maximum(np.asarray(sol2, dtype=float), 1e-300))
    extent = float(np.hypot(np.ptp(rho), np.ptp(eta)))
    step = LCURVE_RESOLUTION * extent
    keep = [0]
    for i in range(1, grid.size if step > 0.0 else 0):
        if np.hypot(rho[i] - rho[keep[-1]], eta[i] - eta[keep[-1]]) >= step:
            keep.append(i)
    if len(keep) < 3:
        return float(grid[grid.size // 2])
    keep = np.asarray(keep)
    x, y = rho[keep], eta[keep]
    ax, ay = x[1:-1] - x[:-2], y[1:-1] - y[:-2]
    bx, by = x[2:] - x[1:-1], y[2:] - y[1:-1]
    chord = np.hypot(x[2:] - x[:-2], y[2:] - y[:-2])
    # A curve doubling back on itself has a zero chord and a zero cross product: curvature 0, not NaN.
    curvature = 2.0 * (ax * by - ay * bx) / np.maximum(np.hypot(ax, ay) * np.hypot(bx, by) * chord, 1e-300)
    top, tie = float(curvature.max()), LCURVE_TIE / extent
    if top <= tie:  # straight or bending the wrong way only: no corner
        return float(grid[grid.size // 2])
    best = int(np.flatnonzero(curvature >= top - tie)[-1])
    return float(grid[keep[1:-1][best]])
