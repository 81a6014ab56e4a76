"""Compiled kernels of the bridge models, the numba source: the closed-form beam's sine series and
the 1-D Hermite fields along lines (values, slopes, window averages, a point's basis values) that
a plate's mode shapes and influence fields are evaluated with (:mod:`core.bridge.hermite`, which
re-exports them).

Their callers use them through :mod:`core.bridge._kernels`, which loads their ahead-of-time build
when it is current (:mod:`core._compiled`; ``AHEAD_OF_TIME`` below) and this module otherwise.
"""
from __future__ import annotations

import numpy as np
from numba import njit

_V, _M = "f8[::1]", "f8[:, ::1]"  # float64, C-contiguous

#: Signatures of the ahead-of-time build (:mod:`core._compiled`), as the beam and the plate's
#: models and fields pass them.
AHEAD_OF_TIME = {
    "sine_series": f"void({_V}, i8, {_M}, {_M})",
    "line_values": f"void({_M}, f8, i8, {_V}, i8, f8, {_M})",
    "line_values_and_slopes": f"void({_M}, f8, i8, {_V}, {_M}, {_M})",
    "line_window_average": f"void({_M}, {_M}, f8, i8, {_V}, f8, f8, {_M})",
    "point_weights": f"i8(f8, f8, i8, {_V})",
}

#: :data:`core.bridge.hermite._NODE_SNAP`, the element search's snap to a node (a fraction of the
#: element length). Repeated because numba compiles a global in as a constant and this module may
#: not import hermite (hermite imports it, through the façade); tests/core/test_compiled.py checks
#: that the two agree.
_NODE_SNAP = 1e-9


@njit(cache=True)
def sine_series(theta, n, sin_out, cos_out):
    """``sin(j θ)`` and ``cos(j θ)`` for j = 1..n at every θ, by rotating (cos θ, sin θ) j times.

    One sine and one cosine per point instead of per point and term (the closed-form beam's mode
    shapes and slopes at every step); the rotation's round-off grows like j·ε (≈ 1e-14 at j = 100).
    ``sin_out`` and ``cos_out`` have shape (theta.size, n).
    """
    for p in range(theta.size):
        c1 = np.cos(theta[p])
        s1 = np.sin(theta[p])
        c = c1
        s = s1
        for j in range(n):
            sin_out[p, j] = s
            cos_out[p, j] = c
            c, s = c * c1 - s * s1, s * c1 + c * s1


@njit(cache=True, inline="always")
def _element_of(x, length, n_el):
    """Element and local coordinate of a point in ``[0, length]``, as :func:`~core.bridge.hermite.locate` (``side="right"``)."""
    u = min(max(x, 0.0), length) * (n_el / length)
    e = min(max(int(np.floor(u + _NODE_SNAP)), 0), n_el - 1)
    return e, min(max(u - e, 0.0), 1.0)


@njit(cache=True)
def line_values(coef, length, n_el, x, order, tol, out):
    """Values (``order`` 0) or x-slopes (``order`` 1) of 1-D Hermite fields at points, into ``out``.

    ``coef`` (n_dofs, k) holds ``k`` fields on the grid (one column each); row ``p`` of ``out``
    (n_points, k) gets ``Σ_a N_a(x_p) coef[2e + a, :]``, or 0 for a point further than ``tol`` (m)
    outside ``[0, length]`` (or NaN). Points are placed in elements as :func:`~core.bridge.hermite.locate` does with
    ``side="right"`` (the same element and local coordinate, the same four terms), so a point
    costs 4·k multiply-adds and no temporary arrays.
    """
    if order == 2:  # values and slopes together
        raise ValueError("order must be 0 or 1 (line_values_and_slopes gives both)")
    _line_values(coef, length, n_el, x, order, tol, out, out)


@njit(cache=True)
def line_values_and_slopes(coef, length, n_el, x, values, slopes):
    """:func:`line_values` of orders 0 and 1 at once (one element search per point), for points on the grid."""
    _line_values(coef, length, n_el, x, 2, np.inf, values, slopes)


@njit(cache=True, inline="always")
def _shape_values(t, le):
    """N1..N4 at local coordinate ``t`` of an element of length ``le`` (see :mod:`core.bridge.hermite`)."""
    t2 = t * t
    t3 = t2 * t
    return 1.0 - 3.0 * t2 + 2.0 * t3, le * (t - 2.0 * t2 + t3), 3.0 * t2 - 2.0 * t3, le * (t3 - t2)


@njit(cache=True, inline="always")
def _shape_slopes(t, le):
    """dN1/dx..dN4/dx at local coordinate ``t`` (1/m for N1, N3; dimensionless for N2, N4)."""
    a = 6.0 * (t * t - t) / le
    return a, 1.0 - 4.0 * t + 3.0 * t * t, -a, 3.0 * t * t - 2.0 * t


@njit(cache=True, inline="always")
def _line_values(coef, length, n_el, x, order, tol, out, out_slope):
    """Order 0 or 1 into ``out``; order 2: values into ``out`` and slopes into ``out_slope``."""
    le = length / n_el
    k = coef.shape[1]
    for p in range(x.size):
        xp = x[p]
        if not (xp >= -tol and xp <= length + tol):
            for j in range(k):
                out[p, j] = 0.0
                out_slope[p, j] = 0.0
            continue
        e, t = _element_of(xp, length, n_el)
        d = 2 * e
        n1, n2, n3, n4 = _shape_slopes(t, le) if order == 1 else _shape_values(t, le)
        for j in range(k):
            out[p, j] = n1 * coef[d, j] + n2 * coef[d + 1, j] + n3 * coef[d + 2, j] + n4 * coef[d + 3, j]
        if order == 2:
            n1, n2, n3, n4 = _shape_slopes(t, le)
            for j in range(k):
                out_slope[p, j] = (n1 * coef[d, j] + n2 * coef[d + 1, j] + n3 * coef[d + 2, j]
                                   + n4 * coef[d + 3, j])


@njit(cache=True)
def point_weights(u, length, n_el, w):
    """Dense basis values ``w`` (n_dofs,) at one point ``u`` in ``[0, length]``: ``w · c`` is the field
    there. Returns the element ``e``: only ``w[2e:2e + 4]`` are non-zero."""
    e, t = _element_of(u, length, n_el)
    w[:] = 0.0
    w[2 * e], w[2 * e + 1], w[2 * e + 2], w[2 * e + 3] = _shape_values(t, length / n_el)
    return e


@njit(cache=True, inline="always")
def _integrated_shapes(t, le):
    """``∫_0^ξ N_k dx`` (m) over the first ``t`` (local coordinate) of an element of length ``le``."""
    t2 = t * t
    t3 = t2 * t
    t4 = t3 * t
    return (le * (t - t3 + 0.5 * t4), le * le * (0.5 * t2 - 2.0 * t3 / 3.0 + 0.25 * t4), le * (t3 - 0.5 * t4),
            le * le * (0.25 * t4 - t3 / 3.0))


@njit(cache=True)
def line_window_average(coef, cumulative, length, n_el, x, a, tol, out):
    """Averages of 1-D Hermite fields over windows ``[x − a/2, x + a/2]``, into ``out`` (n, k).

    The window is clipped to ``[0, length]`` but the average is over its whole length ``a`` (the
    part beyond an end counts as zero); a point further than ``tol`` (m) off ``[0, length]`` (or
    NaN) gives 0. Each average is a difference of the fields' antiderivative at the window's ends
    (``cumulative`` from :func:`~core.bridge.hermite.cumulative_integrals`), so a point costs two partial-element
    integrals whatever the window's length.
    """
    k = coef.shape[1]
    le = length / n_el
    inv_a = 1.0 / a
    for p in range(x.size):
        xp = x[p]
        if not (xp >= -tol and xp <= length + tol):
            for j in range(k):
                out[p, j] = 0.0
            continue
        # ∫_0^u = the whole elements before u (cumulative) + the part of u's element, at both ends;
        # the helpers are inlined (numba compiles calls to them markedly slower).
        e1, t = _element_of(min(max(xp + 0.5 * a, 0.0), length), length, n_el)
        a0, a1, a2, a3 = _integrated_shapes(t, le)
        e0, t = _element_of(min(max(xp - 0.5 * a, 0.0), length), length, n_el)
        b0, b1, b2, b3 = _integrated_shapes(t, le)
        d1, d0 = 2 * e1, 2 * e0
        for j in range(k):
            upper = (cumulative[e1, j] + a0 * coef[d1, j] + a1 * coef[d1 + 1, j] + a2 * coef[d1 + 2, j]
                     + a3 * coef[d1 + 3, j])
            lower = (cumulative[e0, j] + b0 * coef[d0, j] + b1 * coef[d0 + 1, j] + b2 * coef[d0 + 2, j]
                     + b3 * coef[d0 + 3, j])
            out[p, j] = (upper - lower) * inv_a


def warm_up() -> None:
    """Compile (and cache on disk) the bridge models' kernels, each on a one-element grid."""
    sine_series(np.zeros(2), 3, np.empty((2, 3)), np.empty((2, 3)))
    coef = np.ones((4, 1))
    x, out = np.array([0.5]), np.empty((1, 1))
    line_values(coef, 1.0, 1, x, 0, 1e-9, out)
    line_values_and_slopes(coef, 1.0, 1, x, out, np.empty((1, 1)))
    line_window_average(coef, np.zeros((2, 1)), 1.0, 1, x, 0.5, 1e-9, out)
    point_weights(0.5, 1.0, 1, np.empty(4))
