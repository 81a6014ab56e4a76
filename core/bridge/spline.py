"""Bicubic interpolating splines through gridded samples, with x-derivatives up to the second.

The numerical machinery behind :class:`~core.bridge.gridded.ModalFileModel`: the mode shapes of a
modal file are sampled on a rectangular grid of deck points and interpolated by tensor-product
splines (not-a-knot end conditions, as :func:`scipy.interpolate.make_interp_spline` builds them), so
that slopes and curvatures, hence strains, exist everywhere.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["GridInterpolant"]


def _basis(knots: np.ndarray, degree: int, n_coef: int, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Non-zero B-spline basis functions at points (Cox–de Boor, vectorised over points).

    Parameters
    ----------
    knots : ndarray, shape (n_coef + degree + 1,)
        Clamped knot vector.
    degree : int
        Polynomial degree (0 … 3).
    n_coef : int
        Number of coefficients (basis functions).
    u : ndarray, shape (n,)
        Evaluation points, already clipped into the knot range.

    Returns
    -------
    first : ndarray of int, shape (n,)
        Index of the first of the ``degree + 1`` basis functions that are non-zero at each point.
    values : ndarray, shape (n, degree + 1)
        Their values.
    """
    span = np.searchsorted(knots, u, side="right") - 1
    np.clip(span, degree, n_coef - 1, out=span)
    # Work on lists of contiguous 1-D arrays: column slices of 2-D arrays are slower.
    values = [np.ones(u.size)]
    left = [None] * (degree + 1)
    right = [None] * (degree + 1)
    for j in range(1, degree + 1):
        left[j] = u - knots[span + 1 - j]
        right[j] = knots[span + j] - u
        saved = None
        for r in range(j):
            temp = values[r] / (right[r + 1] + left[j - r])
            term = right[r + 1] * temp
            values[r] = term if saved is None else saved + term
            saved = left[j - r] * temp
        values.append(saved)
    return span - degree, np.stack(values, axis=1)


def _derivative_coefficients(coef: np.ndarray, knots: np.ndarray, degree: int, axis: int):
    """Coefficients, knots and degree of the derivative of a spline along ``axis``.

    The derivative of ``Σ c_i B_{i,k}`` is ``Σ k (c_{i+1} − c_i) / (t_{i+k+1} − t_{i+1}) B_{i,k−1}``
    on the knot vector with its first and last knot removed.
    """
    c = np.moveaxis(coef, axis, 0)
    denom = knots[degree + 1 : degree + c.shape[0]] - knots[1 : c.shape[0]]
    shape = (-1,) + (1,) * (c.ndim - 1)
    dc = degree * (c[1:] - c[:-1]) / denom.reshape(shape)
    return np.moveaxis(dc, 0, axis), knots[1:-1], degree - 1


@dataclass(frozen=True)
class _Surface:
    """Tensor-product spline coefficients of all modes, flattened for a sparse contraction.

    ``values(points) = W @ coef`` where row ``p`` of the sparse ``W`` holds the products of the
    y and x basis functions that are non-zero at point ``p``.
    """

    coef: np.ndarray  # (ny_coef * nx_coef, n_modes), row index iy * nx_coef + ix
    x_knots: np.ndarray
    x_degree: int
    nx_coef: int


class GridInterpolant:
    """Bicubic interpolation of gridded mode data, with x-derivatives up to second order."""

    def __init__(self, x: np.ndarray, y: np.ndarray, shapes: np.ndarray, strain_shapes: np.ndarray | None):
        from scipy.interpolate import make_interp_spline  # here: only imported modes need it, and it is a slow import

        self.x = x
        self.y = y
        self.n_modes = shapes.shape[0]
        self.x_degree = 3
        if y.size >= 2:
            self.y_degree = min(3, y.size - 1)
            # Fit along y once; every x-derivative order reuses the same y spline.
            self.y_knots = make_interp_spline(y, np.zeros(y.size), k=self.y_degree).t
        else:
            self.y_degree = 0
            self.y_knots = None
        self.ny_coef = y.size
        self.deflection = self._fit(shapes, max_order=2)
        self.strain = None if strain_shapes is None else self._fit(strain_shapes, max_order=0)

    def _fit(self, data: np.ndarray, max_order: int) -> list[_Surface]:
        # (n_modes, ny, nx) -> (nx, ny, n_modes) so that the coefficient axes lead.
        from scipy.interpolate import make_interp_spline

        values = np.ascontiguousarray(np.transpose(data, (2, 1, 0)), dtype=float)
        sx = make_interp_spline(self.x, values, k=self.x_degree, axis=0)
        coef = sx.c  # (nx_coef, ny, n_modes)
        if self.y_degree:
            coef = make_interp_spline(self.y, coef, k=self.y_degree, axis=1).c  # (ny_coef, nx_coef, M)
        else:
            coef = np.transpose(coef, (1, 0, 2))  # (1, nx_coef, M)
        surfaces = []
        knots, degree = sx.t, self.x_degree
        for order in range(max_order + 1):
            if order:
                coef, knots, degree = _derivative_coefficients(coef, knots, degree, axis=1)
            flat = np.ascontiguousarray(coef.reshape(-1, self.n_modes))
            flat.flags.writeable = False
            surfaces.append(_Surface(flat, knots, degree, coef.shape[1]))
        return surfaces

    def y_basis(self, y: np.ndarray):
        if not self.y_degree:
            return None
        return _basis(self.y_knots, self.y_degree, self.ny_coef, y)

    def evaluate(self, surface: _Surface, x: np.ndarray, ybasis, keep: np.ndarray | None) -> np.ndarray:
        """Contract the basis weights at the points with a surface's coefficients."""
        n = x.size
        if n == 0:
            return np.zeros((0, self.n_modes))
        ix0, wx = _basis(surface.x_knots, surface.x_degree, surface.nx_coef, x)
        cols_x = ix0[:, None] + np.arange(surface.x_degree + 1)
        if ybasis is None:
            cols, weights = cols_x, wx
        else:
            iy0, wy = ybasis
            rows_y = iy0[:, None] + np.arange(self.y_degree + 1)
            cols = (rows_y[:, :, None] * surface.nx_coef + cols_x[:, None, :]).reshape(n, -1)
            weights = (wy[:, :, None] * wx[:, None, :]).reshape(n, -1)
        if keep is not None:
            weights = weights * keep[:, None]
        import scipy.sparse as sp  # lazily: a run on a plate or beam never needs it

        per_row = cols.shape[1]
        matrix = sp.csr_matrix(
            (weights.ravel(), cols.ravel(), np.arange(0, n * per_row + 1, per_row)),
            shape=(n, surface.coef.shape[0]),
        )
        return np.asarray(matrix @ surface.coef)
