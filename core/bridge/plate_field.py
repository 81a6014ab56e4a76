"""Fields on the plate's mesh evaluated quickly at many points (:class:`PlateField`): mode shapes,
static influence fields and their tyre-patch averages along wheel lines.
"""
from __future__ import annotations

import numpy as np

from ..vehicles import contact
from . import hermite
from .deck import EDGE_TOL, on_deck, point_on_deck
from .plate_fe import _hermite_rows


#: Recently stacked lines of several fields: key (field ids, y0, half width) → (fields, coef, cumulative).
_STACKS: dict = {}


def _stacked_line(fields, y0: float, half_width: float | None):
    """``(coef, cumulative)`` of several fields along one line, columns side by side (see
    :meth:`PlateField._line`); None off the deck. Kept for the few field sets the solver and the
    identification ask for on every run (the entry holds its fields, so their ids stay theirs)."""
    if len(fields) == 1:
        return fields[0]._line(y0, half_width)
    key = (tuple(id(f) for f in fields), y0, half_width)
    hit = _STACKS.get(key)
    if hit is not None:
        return hit[1]
    parts = [f._line(y0, half_width) for f in fields]
    if parts[0] is None:
        line = None
    else:
        line = (np.ascontiguousarray(np.hstack([q[0] for q in parts])),
                None if half_width is None else np.ascontiguousarray(np.hstack([q[1] for q in parts])))
    if len(_STACKS) >= 16:
        _STACKS.clear()
    _STACKS[key] = (tuple(fields), line)
    return line


class PlateField:
    """A bicubic BFS field ``Σ_ab U[a, b] X_a(x) Y_b(y)`` evaluated quickly at many points.

    The coefficients are regrouped per element into ``(nx, ny, 4, 4)`` blocks, so a point costs a
    contiguous gather of 16 numbers and two 4-vector contractions (no sparse matrix is built).

    Parameters
    ----------
    length, width : float
        Deck extent (m).
    nx, ny : int
        Elements along x and y.
    coefficients : ndarray, shape (2(nx+1), 2(ny+1))
        Full tensor-DOF coefficients (constrained DOFs zero).
    dofs_free : ndarray, shape (n_free,), optional
        The same field on the free DOFs (kept for :func:`core.responses.rows.inertia_response_fe`).
    """

    def __init__(self, length: float, width: float, nx: int, ny: int, coefficients: np.ndarray,
                 dofs_free: np.ndarray | None = None):
        self.length, self.width, self.nx, self.ny = float(length), float(width), int(nx), int(ny)
        c = np.asarray(coefficients, dtype=float)
        self.coefficients = c
        ax = 2 * np.arange(self.nx)[:, None] + np.arange(4)[None, :]  # (nx, 4)
        ay = 2 * np.arange(self.ny)[:, None] + np.arange(4)[None, :]  # (ny, 4)
        blocks = c[ax[:, None, :, None], ay[None, :, None, :]]  # (nx, ny, 4, 4)
        self._blocks = np.ascontiguousarray(blocks.reshape(self.nx * self.ny, 16))
        self._lex = self.length / self.nx
        self._ley = self.width / self.ny
        self.dofs_free = dofs_free
        self._line_cache: dict = {}
        for arr in (self.coefficients, self._blocks) + (() if dofs_free is None else (dofs_free,)):
            arr.flags.writeable = False

    #: Points on at most this many distinct lines ``y = const`` (wheels run along lines) are
    #: evaluated line by line: the field is reduced once per line to a 1-D Hermite field along x
    #: (kept, keyed by the line), then a point costs 4 terms (the same sums as the 16-term tensor
    #: product, regrouped, so values agree with the point-by-point path to round-off).
    _MAX_LINES = 16

    def _lines(self, y: np.ndarray):
        """``[(y0, rows)]`` per distinct lateral position (``rows`` None: all points), or None for
        points scattered over more than ``_MAX_LINES`` lines."""
        y0 = y[0]
        if np.all(y == y0):
            return [(float(y0), None)]
        lines = np.unique(y)
        if lines.size > self._MAX_LINES:
            return None
        return [(float(v), np.flatnonzero(y == v)) for v in lines]

    def _line(self, y0: float, half_width: float | None):
        """The field along the line ``y = y0`` as 1-D DOFs (n_x_dofs, 1): its values there
        (``half_width`` None) or its averages over ``[y0 − half_width, y0 + half_width]``, with
        their running integrals along x (for window averages); None for a line off the deck."""
        key = (y0, half_width)
        hit = self._line_cache.get(key)
        if hit is not None or key in self._line_cache:
            return hit
        if not point_on_deck(0.0, y0, self.length, self.width):
            coef = None
        else:
            n_y_dofs = self.coefficients.shape[1]
            if half_width is None:
                w = np.empty(n_y_dofs)
                hermite.point_weights(min(max(y0, 0.0), self.width), self.width, self.ny, w)
            else:
                w = contact.patch_weights(y0, half_width, self.width, self.ny, n_y_dofs)
            along = np.ascontiguousarray((self.coefficients @ w)[:, None])
            cumulative = None if half_width is None else hermite.cumulative_integrals(along, self.length, self.nx)
            coef = (along, cumulative)
        if len(self._line_cache) >= 4 * self._MAX_LINES:
            self._line_cache.clear()
        self._line_cache[key] = coef
        return coef

    def same_mesh(self, other) -> bool:
        """True when ``other`` is a PlateField on the same deck and mesh (so they evaluate together)."""
        return (isinstance(other, PlateField) and (self.length, self.width, self.nx, self.ny)
                == (other.length, other.width, other.nx, other.ny))

    @staticmethod
    def along_lines(fields, x: np.ndarray, y: np.ndarray, patch: tuple[float, float] | None = None):
        """Several fields of one mesh at the same points, (n_points, n_fields), or None when the points
        are scattered over more than ``_MAX_LINES`` lines (evaluate each field on its own then).

        ``patch`` ``(length_m, width_m)``: each value is the field's exact average over the patch
        centred on the point (see :meth:`patch_average`); None: point values. Points off the deck
        (or NaN) give 0.
        """
        first = fields[0]
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        out = np.zeros((x.size, len(fields)))
        if x.size == 0:
            return out
        lines = first._lines(y)
        if lines is None:
            return None
        tol = EDGE_TOL * max(first.length, 1.0)
        half_width = None if patch is None else 0.5 * patch[1]
        for y0, rows in lines:
            line = _stacked_line(fields, y0, half_width)
            if line is None:
                continue  # a line off the deck feels nothing
            coef, cumulative = line
            xr = np.ascontiguousarray(x if rows is None else x[rows])
            vals = out if rows is None else np.empty((xr.size, len(fields)))
            if patch is None:
                hermite.line_values(coef, first.length, first.nx, xr, 0, tol, vals)
            else:
                hermite.line_window_average(coef, cumulative, first.length, first.nx, xr, patch[0], tol, vals)
            if rows is not None:
                out[rows] = vals
        return out

    def __call__(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        vals = PlateField.along_lines([self], x, y)
        return self._at_points(x, y) if vals is None else vals[:, 0]

    def _at_points(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Values at scattered points: one element's 16 coefficients and the tensor product each."""
        out = np.zeros(x.size)
        inside = on_deck(x, y, self.length, self.width)
        if not inside.all():
            x, y = x[inside], y[inside]
        if x.size:
            ex, xi = hermite.locate(np.clip(x, 0.0, self.length), self.length, self.nx)
            ey, eta = hermite.locate(np.clip(y, 0.0, self.width), self.width, self.ny)
            bx = hermite.shape_functions(xi, self._lex)  # (n, 4)
            by = hermite.shape_functions(eta, self._ley)  # (n, 4)
            blk = self._blocks[ex * self.ny + ey].reshape(-1, 4, 4)
            vals = np.einsum("pa,pab,pb->p", bx, blk, by, optimize=False)
            if inside.all():
                return vals
            out[inside] = vals
        return out

    def patch_average(self, x: np.ndarray, y: np.ndarray, length_m: float, width_m: float) -> np.ndarray:
        """The field averaged exactly over a ``length_m × width_m`` patch centred on each point (:mod:`core.vehicles.contact`)."""
        vals = PlateField.along_lines([self], x, y, (length_m, width_m))
        if vals is not None:
            return vals[:, 0]
        out = np.empty(x.size)
        contact.plate_patch_average(self._blocks, self.nx, self.ny, self.length, self.width,
                                    np.ascontiguousarray(x, float), np.ascontiguousarray(y, float), length_m,
                                    width_m, out)
        return out

    def grid(self, xg: np.ndarray, yg: np.ndarray) -> np.ndarray:
        """Values on the tensor grid ``xg × yg``, shape (ny, nx), by two dense 1-D products."""
        gx = _hermite_rows(xg, self.length, self.nx, self.coefficients.shape[0])
        gy = _hermite_rows(yg, self.width, self.ny, self.coefficients.shape[1])
        return gy @ self.coefficients.T @ gx.T
