"""Compiled kernels of the identification, the numba source: the per-step method's Tikhonov sums
over a λ grid, the whole-crossing method's banded Cholesky factorisation, solve, scores and exact
GCV trace, and the running median of its noise estimate.

The strategies call them through :mod:`core.identification._kernels`, which loads their
ahead-of-time build when it is current (:mod:`core._compiled`; ``AHEAD_OF_TIME`` below) and this
module otherwise.
"""
from __future__ import annotations

import numpy as np
from numba import njit

_V, _M, _INDEX = "f8[::1]", "f8[:, ::1]", "i8[::1]"  # float64 and int64 (CSR indices), C-contiguous

#: Signatures of the ahead-of-time build (:mod:`core._compiled`), as the strategies pass them: the
#: per-step method's λ grid is its read-only default or a grid given to it, the whole-crossing
#: method's CSR index arrays are int64. (pycc compiles with numba's default error model, so the
#: build of ``tikhonov_filter_sums`` checks its divisions for zero: the same numbers, a little slower.)
AHEAD_OF_TIME = {
    "running_median": f"void({_M}, i8, {_M})",
    "banded_cholesky": f"i8({_M})",
    "banded_cholesky_solve": f"void({_M}, {_M})",
    "banded_inverse_band": f"void({_M}, {_M})",  # the 95 % bands' posterior variances (uncertainty.py)
    "smoothed_solution_scores": (f"Tuple((i8, f8, f8, f8, i8))({_M}, {_M}, f8, f8, {_V}, b1, {_INDEX}, {_INDEX}, "
                                 f"{_V}, {_V}, {_INDEX}, {_INDEX}, {_V}, {_V})"),
    "tikhonov_filter_sums": tuple(f"void({_V}, {_V}, {_V}, {grid}, {_V}, {_V}, {_V})"
                                  for grid in ("Array(float64, 1, 'C', readonly=True)", _V)),
}


@njit(cache=True)
def running_median(values, size, out):
    """Median of the ``size`` (odd) samples centred on each sample, per column; the ends are
    extended with the first and last sample (like ``scipy.ndimage.median_filter(mode="nearest")``,
    and with the same values: a median is one of the samples, whatever the algorithm).

    The window is kept sorted: each step removes the sample leaving it and inserts the one
    entering, O(size) per sample instead of a selection over the whole window.
    """
    n, m = values.shape
    half = size // 2
    window = np.empty(size)
    for col in range(m):
        for k in range(size):
            window[k] = values[min(max(k - half, 0), n - 1), col]
        window.sort()
        out[0, col] = window[half]
        for i in range(1, n):
            leaving = values[min(max(i - 1 - half, 0), n - 1), col]
            entering = values[min(i + half, n - 1), col]
            lo, hi = 0, size - 1  # find an element equal to the leaving sample
            while lo < hi:
                mid = (lo + hi) // 2
                if window[mid] < leaving:
                    lo = mid + 1
                else:
                    hi = mid
            pos = lo
            # Shift the neighbours over the freed slot until the entering sample fits.
            while pos > 0 and window[pos - 1] > entering:
                window[pos] = window[pos - 1]
                pos -= 1
            while pos < size - 1 and window[pos + 1] < entering:
                window[pos] = window[pos + 1]
                pos += 1
            window[pos] = entering
            out[i, col] = window[half]


@njit(cache=True)
def banded_cholesky(ab):
    """Cholesky factor ``U`` (``A = UᵀU``) of a symmetric positive definite band matrix, in place.

    ``ab`` holds the upper band in LAPACK's layout (``ab[kd + i − j, j] = A[i, j]``), and the
    arithmetic is LAPACK's unblocked ``dpbtf2``. A compiled loop because with a band of a few
    diagonals the library's per-row calls cost several times the arithmetic. Returns 0, or
    j + 1 when the leading minor of order j + 1 is not positive.
    """
    kd = ab.shape[0] - 1
    n = ab.shape[1]
    for j in range(n):
        ajj = ab[kd, j]
        if not ajj > 0.0:
            return j + 1
        ajj = np.sqrt(ajj)
        ab[kd, j] = ajj
        kn = min(kd, n - 1 - j)
        if kn > 0:
            rec = 1.0 / ajj
            for i in range(1, kn + 1):  # row j of U right of the diagonal
                ab[kd - i, j + i] *= rec
            for c in range(1, kn + 1):  # rank-one update of the trailing block (upper part)
                temp = -ab[kd - c, j + c]
                for r in range(1, c + 1):
                    ab[kd + r - c, j + c] += ab[kd - r, j + r] * temp
    return 0


@njit(cache=True, inline="always")
def _banded_forward(cb, rhs):
    """``Uᵀ y = b`` for every column of ``rhs`` in place (the first half of :func:`banded_cholesky_solve`)."""
    kd = cb.shape[0] - 1
    n = cb.shape[1]
    k = rhs.shape[1]
    for j in range(n):
        d = cb[kd, j]
        for col in range(k):
            temp = rhs[j, col]
            for i in range(max(0, j - kd), j):
                temp -= cb[kd + i - j, j] * rhs[i, col]
            rhs[j, col] = temp / d


@njit(cache=True, inline="always")
def _banded_backward(cb, rhs, k):
    """``U x = y`` for the first ``k`` columns of ``rhs`` in place (the second half)."""
    kd = cb.shape[0] - 1
    n = cb.shape[1]
    for j in range(n - 1, -1, -1):
        d = cb[kd, j]
        for col in range(k):
            if rhs[j, col] != 0.0:
                rhs[j, col] /= d
                temp = rhs[j, col]
                for i in range(j - 1, max(0, j - kd) - 1, -1):
                    rhs[i, col] -= temp * cb[kd + i - j, j]


@njit(cache=True)
def banded_cholesky_solve(cb, rhs):
    """Solve ``UᵀU x = b`` for every column of ``rhs`` (n, k) in place, ``U`` from
    :func:`banded_cholesky` (LAPACK ``dpbtrs``: a transposed then a plain banded triangular solve,
    the same operations per column; the columns advance together so their divisions overlap)."""
    _banded_forward(cb, rhs)
    _banded_backward(cb, rhs, rhs.shape[1])


@njit(cache=True)
def _csr_residual2(indptr, indices, data, f, b):
    """``|M f − b|²`` for a CSR matrix ``M`` (``b`` None-like when empty: pass a zero-length array)."""
    total = 0.0
    for row in range(indptr.size - 1):
        acc = 0.0
        for k in range(indptr[row], indptr[row + 1]):
            acc += data[k] * f[indices[k]]
        if b.size:
            acc -= b[row]
        total += acc * acc
    return total


@njit(cache=True)
def smoothed_solution_scores(ab_data, ab_smooth, alpha, beta, rhs0, want_trace, a_indptr, a_indices, a_data, b,
                             d_indptr, d_indices, d_data, f_out):
    """One α of the whole-crossing method: solve ``(AᵀA + α DᵀD + β I) f = rhs0`` and score it.

    ``ab_data``, ``ab_smooth``: upper banded ``AᵀA`` (plus any fixed form) and ``DᵀD``. Writes ``f``
    into ``f_out`` and returns ``(info, |A f − b|², |D f|², trace, rows)``: with ``want_trace``,
    ``trace`` is the exact ``trace(A N⁻¹ Aᵀ)`` (:func:`banded_inverse_band`, :func:`csr_hat_trace`)
    and ``rows`` the number of data rows that did not fit the band (0 and 0 without);
    ``info`` non-zero when the matrix is not positive definite (see :func:`banded_cholesky`). One
    compiled pass instead of a dozen library calls, each of which cost more than its arithmetic at
    these sizes.
    """
    ab = ab_data + alpha * ab_smooth
    kd = ab.shape[0] - 1
    n = ab.shape[1]
    for j in range(n):
        ab[kd, j] += beta
    info = banded_cholesky(ab)
    if info:
        return info, 0.0, 0.0, 0.0, 0
    rhs = np.empty((n, 1))
    for j in range(n):
        rhs[j, 0] = rhs0[j]
    banded_cholesky_solve(ab, rhs)
    for j in range(n):
        f_out[j] = rhs[j, 0]
    trace = 0.0
    outside = 0
    if want_trace:
        zr = np.empty((n, kd + 1))
        banded_inverse_band(ab, zr)
        trace, outside = csr_hat_trace(ab, zr, a_indptr, a_indices, a_data, np.zeros(n))
    r2 = _csr_residual2(a_indptr, a_indices, a_data, f_out, b)
    dev2 = _csr_residual2(d_indptr, d_indices, d_data, f_out, np.zeros(0))
    return 0, r2, dev2, trace, outside


@njit(cache=True, error_model="numpy")  # no zero-division check per λ and entry: s2 + λ > 0 here
def tikhonov_filter_sums(s2, beta, inv_sv, grid, res, sol, fsum):
    """Residual, solution norm and filter-factor sums of Tikhonov regularisation over a λ grid.

    For every ``λ = grid[g]`` with filter factors ``f_i = s2_i / (s2_i + λ)`` (0 where ``s2_i = 0``):
    ``res[g] = Σ ((1 − f_i) β_i)²``, ``sol[g] = Σ (f_i β_i / σ_i)²`` (``inv_sv`` = 1/σ, anything
    where σ = 0) and ``fsum[g] = Σ f_i``, in one pass over the spectrum per λ.
    """
    for g in range(grid.size):
        lam = grid[g]
        r = 0.0
        n = 0.0
        t = 0.0
        for i in range(s2.size):
            b = beta[i]
            if s2[i] == 0.0:
                r += b * b  # f = 0: the whole component stays in the residual
                continue
            f = s2[i] / (s2[i] + lam)
            u = (1.0 - f) * b
            r += u * u
            v = f * b * inv_sv[i]
            n += v * v
            t += f
        res[g] = r
        sol[g] = n
        fsum[g] = t


@njit(cache=True)
def banded_inverse_band(cb, zr):
    """The entries of ``Z = A⁻¹`` inside the band of ``A``, from its Cholesky factor ``U`` (``A = UᵀU``).

    ``cb`` is :func:`banded_cholesky`'s output (upper band, ``cb[kd + i − j, j] = U[i, j]``);
    ``zr`` (n, kd + 1) receives ``Z[i, i + c]`` in ``zr[i, c]``, row by row (``c ≤ n − 1 − i``; the
    rest of the last rows is not written). In O(n·kd²): ``U Z = U⁻ᵀ`` is lower triangular with
    diagonal ``1 / U[i, i]``, so row ``i`` of it on and above the diagonal reads
    ``Σ_k U[i, k] Z[k, j] = δ_ij / U[i, i]`` (``i ≤ j``), i.e. with ``v_k = U[i, k] / U[i, i]``

        Z[i, j] = δ_ij / U[i, i]² − Σ_{i < k ≤ i + kd} v_k Z[k, j],

    and for ``i ≤ j ≤ i + kd`` every ``Z[k, j]`` on the right is within the band and belongs to a
    later row (or, for ``j = i``, to row ``i``'s own entries right of the diagonal, found first):
    the band of ``Z`` follows from the last row upwards without any entry outside it.
    """
    kd = cb.shape[0] - 1
    n = cb.shape[1]
    v = np.empty(kd + 1)
    for i in range(n - 1, -1, -1):
        kn = min(kd, n - 1 - i)
        rec = 1.0 / cb[kd, i]  # not in the chain from row to row: overlaps with the previous row's sums
        for e in range(1, kn + 1):
            v[e] = cb[kd - e, i + e] * rec
        # Each sum ends with its most recently computed term (the previous row's diagonal, then this
        # row's first entry right of it): the recurrence is latency-bound, ~1.4x faster in this order.
        for c in range(kn, 0, -1):  # Z[i, i + c]
            j = i + c
            acc = 0.0
            for e in range(kn, c, -1):  # k = i + e > j: Z[k, j] = Z[j, k]
                acc += v[e] * zr[j, e - c]
            for e in range(c, 0, -1):  # k ≤ j
                acc += v[e] * zr[i + e, c - e]
            zr[i, c] = -acc
        acc = 0.0
        for e in range(kn, 0, -1):
            acc += v[e] * zr[i, e]
        zr[i, 0] = rec * rec - acc


@njit(cache=True)
def csr_hat_trace(cb, zr, indptr, indices, data, work):
    """``trace(M A⁻¹ Mᵀ) = Σ_r m_rᵀ Z m_r`` for a CSR matrix ``M`` (rows ``m_r``), ``A = UᵀU``.

    ``cb``: ``U`` as :func:`banded_cholesky` leaves it; ``zr``: the band of ``Z = A⁻¹`` row by row,
    from :func:`banded_inverse_band`. A row whose non-zeros all lie within ``kd`` columns of each other
    needs only that band; any other row is done exactly by a forward solve ``Uᵀ y = m_r``
    (``m_rᵀ Z m_r = |y|²``, from its first non-zero column on). ``work`` (n,) must be zeros and is
    left so. Returns ``(trace, number of rows solved instead of read from the band)``.
    """
    kd = cb.shape[0] - 1
    n = cb.shape[1]
    trace = 0.0
    outside = 0
    for row in range(indptr.size - 1):
        start, stop = indptr[row], indptr[row + 1]
        if stop == start:
            continue
        lo = indices[start]
        hi = lo
        for p in range(start, stop):
            lo = min(lo, indices[p])
            hi = max(hi, indices[p])
        if hi - lo <= kd:
            acc = 0.0
            for p in range(start, stop):
                ip = indices[p]
                acc += data[p] * data[p] * zr[ip, 0]
                for q in range(p + 1, stop):
                    iq = indices[q]
                    z = zr[ip, iq - ip] if ip <= iq else zr[iq, ip - iq]
                    acc += 2.0 * data[p] * data[q] * z
            trace += acc
            continue
        outside += 1
        for p in range(start, stop):
            work[indices[p]] += data[p]
        acc = 0.0
        for j in range(lo, n):
            temp = work[j]
            for i in range(max(lo, j - kd), j):
                temp -= cb[kd + i - j, j] * work[i]
            temp /= cb[kd, j]
            work[j] = temp
            acc += temp * temp
        for j in range(lo, n):
            work[j] = 0.0
        trace += acc
    return trace, outside


def warm_up() -> None:
    """Compile (and cache on disk) the identification's kernels on a three-unknown problem."""
    running_median(np.zeros((4, 1)), 3, np.empty((4, 1)))
    band = np.array([[0.0, 0.5, 0.5], [2.0, 2.0, 2.0]])  # upper band of a positive definite matrix
    banded_cholesky(band)
    banded_cholesky_solve(band, np.ones((3, 2)))
    # CSR index arrays as the whole-crossing method builds them (int64): two data rows, no smoothness rows
    a_indptr, a_indices = np.array([0, 1, 2], dtype=np.int64), np.array([0, 1], dtype=np.int64)
    d_indptr, d_indices = np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    smoothed_solution_scores(band, np.zeros_like(band), 1.0, 0.0, np.ones(3), True, a_indptr, a_indices,
                             np.ones(2), np.ones(2), d_indptr, d_indices, np.zeros(0), np.empty(3))
    banded_inverse_band(band, np.empty((3, 2)))
    csr_hat_trace(band, np.zeros((3, 2)), a_indptr, a_indices, np.ones(2), np.zeros(3))
    tikhonov_filter_sums(np.ones(2), np.ones(2), np.ones(2), np.ones(2), np.empty(2), np.empty(2), np.empty(2))
