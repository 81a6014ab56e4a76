"""Compiled kernels of the vehicles, the numba source: the road's piecewise cubic profile and its
slope at many points, and the tyre patch's exact averages of bicubic fields
(:mod:`core.vehicles.contact`).

Their callers use them through :mod:`core.vehicles._kernels`, which loads their ahead-of-time build
when it is current (:mod:`core._compiled`; ``AHEAD_OF_TIME`` below) and this module otherwise.
"""
from __future__ import annotations

import numpy as np
from numba import njit

_V, _M = "f8[::1]", "f8[:, ::1]"  # float64, C-contiguous

#: Signatures of the ahead-of-time build (:mod:`core._compiled`), as the road, the patch weights of
#: a plate's line (:func:`core.vehicles.contact.patch_weights`) and a plate field's scattered patch
#: averages pass them.
AHEAD_OF_TIME = {
    "cubic_cells": f"i8({_M}, {_M}, i8, f8, f8, f8, {_V}, {_V}, {_V})",
    "element_pieces": f"i8(f8, f8, i8, f8, i8[::1], {_M})",
    "plate_patch_average": f"void({_M}, i8, i8, f8, f8, {_V}, {_V}, f8, f8, {_V})",
}


@njit(cache=True)
def cubic_cells(cubic, quadratic, first_node, spacing, x_min, x_max, x, values, slopes):
    """A piecewise cubic on a uniform grid (the road) and its slope at points, into ``values``, ``slopes``.

    Cell ``i`` covers ``[(first_node + i)·h, (first_node + i + 1)·h]`` with ``h = spacing``; in its
    local coordinate ``t`` the value is ``c0 + t(c1 + t(c2 + t c3))`` (``cubic[:, i]``) and the slope
    ``d0 + t(d1 + t d2)`` (``quadratic[:, i]``), as :class:`core.vehicles.road.RandomProfile` evaluates them
    in numpy. Returns the index of the first point outside ``[x_min, x_max]`` (or NaN), else −1;
    nothing is written from there on.
    """
    last = cubic.shape[1] - 1
    for p in range(x.size):
        xp = x[p]
        if not (xp >= x_min and xp <= x_max):
            return p
        g = xp / spacing
        i = min(max(int(np.floor(g)) - first_node, 0), last)
        t = g - (i + first_node)
        values[p] = cubic[0, i] + t * (cubic[1, i] + t * (cubic[2, i] + t * cubic[3, i]))
        slopes[p] = quadratic[0, i] + t * (quadratic[1, i] + t * quadratic[2, i])
    return -1


@njit(cache=True)
def _hermite_integrals(t0, t1, le, out):
    """∫ N_k dx over local coordinates [t0, t1] of an element of length ``le`` (m), into ``out[4]``."""
    # Antiderivatives in ξ of N1 = 1 − 3ξ² + 2ξ³, N2 = le(ξ − 2ξ² + ξ³), N3 = 3ξ² − 2ξ³, N4 = le(ξ³ − ξ²).
    a0 = t0 - t0**3 + 0.5 * t0**4
    a1 = t1 - t1**3 + 0.5 * t1**4
    b0 = 0.5 * t0**2 - 2.0 * t0**3 / 3.0 + 0.25 * t0**4
    b1 = 0.5 * t1**2 - 2.0 * t1**3 / 3.0 + 0.25 * t1**4
    c0 = t0**3 - 0.5 * t0**4
    c1 = t1**3 - 0.5 * t1**4
    d0 = 0.25 * t0**4 - t0**3 / 3.0
    d1 = 0.25 * t1**4 - t1**3 / 3.0
    out[0] = le * (a1 - a0)
    out[1] = le * le * (b1 - b0)
    out[2] = le * (c1 - c0)
    out[3] = le * le * (d1 - d0)


@njit(cache=True)
def element_pieces(u0, u1, n_el, le, elems, integrals):
    """Split [u0, u1] (m) at element boundaries; per piece its element and basis integrals."""
    e0 = min(int(np.floor(u0 / le)), n_el - 1)
    e1 = min(int(np.floor(u1 / le)), n_el - 1)
    n = 0
    for e in range(e0, e1 + 1):
        lo = max(u0, e * le)
        hi = min(u1, (e + 1) * le)
        if hi <= lo and e1 > e0:
            continue
        elems[n] = e
        _hermite_integrals((lo - e * le) / le, (hi - e * le) / le, le, integrals[n])
        n += 1
    return n


@njit(cache=True)
def plate_patch_average(blocks, nx, ny, length, width, x, y, a, b, out):
    """Exact patch averages of a bicubic field at points (see :mod:`core.vehicles.contact`).

    ``blocks[ex * ny + ey]`` holds the 16 coefficients of element (ex, ey) (row-major 4 × 4);
    points off the deck give 0. The average is over the whole patch ``a × b`` (m): the part beyond a
    deck edge (over a support) adds nothing to the station's response.
    """
    lex = length / nx
    ley = width / ny
    max_x = int(np.ceil(a / lex)) + 2
    max_y = int(np.ceil(b / ley)) + 2
    ex = np.empty(max_x, np.int64)
    ey = np.empty(max_y, np.int64)
    ix = np.empty((max_x, 4))
    iy = np.empty((max_y, 4))
    tol_x = 1e-9 * max(length, 1.0)
    tol_y = 1e-9 * max(width, 1.0)
    for p in range(x.size):
        xp, yp = x[p], y[p]
        if xp < -tol_x or xp > length + tol_x or yp < -tol_y or yp > width + tol_y:
            out[p] = 0.0
            continue
        x0 = min(max(xp - 0.5 * a, 0.0), length)
        x1 = min(max(xp + 0.5 * a, 0.0), length)
        y0 = min(max(yp - 0.5 * b, 0.0), width)
        y1 = min(max(yp + 0.5 * b, 0.0), width)
        nxp = element_pieces(x0, x1, nx, lex, ex, ix)
        nyp = element_pieces(y0, y1, ny, ley, ey, iy)
        acc = 0.0
        for i in range(nxp):
            for j in range(nyp):
                base = (ex[i] * ny + ey[j])
                for r in range(4):
                    row = 0.0
                    for c in range(4):
                        row += blocks[base, 4 * r + c] * iy[j, c]
                    acc += ix[i, r] * row
        out[p] = acc / (a * b)  # the part of the patch beyond the deck's edge carries its share elsewhere


def warm_up() -> None:
    """Compile (and cache on disk) the road's kernel on a two-cell profile and the patch kernels on a
    one-element grid."""
    cubic_cells(np.ones((4, 2)), np.ones((3, 2)), 0, 1.0, 0.0, 2.0, np.array([0.5]), np.empty(1), np.empty(1))
    element_pieces(0.25, 0.75, 1, 1.0, np.empty(3, np.int64), np.empty((3, 4)))
    x = np.array([0.5])
    plate_patch_average(np.ones((1, 16)), 1, 1, 1.0, 1.0, x, x, 0.5, 0.5, np.empty(1))
