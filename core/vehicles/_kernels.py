"""Compiled kernels of the road: a piecewise cubic profile and its slope at many points.
"""
from __future__ import annotations

import numpy as np
from numba import njit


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


def warm_up() -> None:
    """Compile (and cache on disk) the road's kernel on a two-cell profile."""
    cubic_cells(np.ones((4, 2)), np.ones((3, 2)), 0, 1.0, 0.0, 2.0, np.array([0.5]), np.empty(1), np.empty(1))
