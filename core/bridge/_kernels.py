"""Compiled kernels of the bridge models: the closed-form beam's sine series.
"""
from __future__ import annotations

import numpy as np
from numba import njit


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


def warm_up() -> None:
    """Compile (and cache on disk) the bridge models' kernels: this module's and the field kernels of
    :mod:`core.bridge.hermite` and :mod:`core.vehicles.contact` (mode shapes, influence fields and tyre
    patches along wheel lines), each on a one-element grid."""
    from ..vehicles import contact
    from . import hermite

    sine_series(np.zeros(2), 3, np.empty((2, 3)), np.empty((2, 3)))
    coef = np.ones((4, 1))
    x, out = np.array([0.5]), np.empty((1, 1))
    hermite.line_values(coef, 1.0, 1, x, 0, 1e-9, out)
    hermite.line_values_and_slopes(coef, 1.0, 1, x, out, np.empty((1, 1)))
    hermite.line_window_average(coef, hermite.cumulative_integrals(coef, 1.0, 1), 1.0, 1, x, 0.5, 1e-9, out)
    hermite.point_weights(0.5, 1.0, 1, np.empty(4))
    contact.patch_weights(0.5, 0.25, 1.0, 1, 4)
    contact.plate_patch_average(np.ones((1, 16)), 1, 1, 1.0, 1.0, x, x, 0.5, 0.5, np.empty(1))
