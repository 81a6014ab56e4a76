"""One-dimensional cubic Hermite finite elements on a uniform grid.

The grid has ``n_el`` elements of equal length ``le = length / n_el`` over ``[0, length]`` and
``n_el + 1`` nodes ``x_i = i · le``. Each node carries two degrees of freedom, the value and the
derivative ``d/dx`` of the interpolated function, ordered so that node ``i`` owns global DOFs
``2i`` (value) and ``2i + 1`` (derivative). Element ``e`` therefore touches the four consecutive
global DOFs ``2e .. 2e + 3``.

On the element, with ``ξ = (x − x_e) / le ∈ [0, 1]``, the shape functions are

* ``N1 = 1 − 3ξ² + 2ξ³``        (value at the left node)
* ``N2 = le (ξ − 2ξ² + ξ³)``    (slope at the left node)
* ``N3 = 3ξ² − 2ξ³``            (value at the right node)
* ``N4 = le (−ξ² + ξ³)``        (slope at the right node)

The interpolant is C¹: values and first derivatives are continuous at nodes, second derivatives
are piecewise linear and jump at nodes. :func:`basis` therefore lets the caller choose the element
a node belongs to (``side="left"`` / ``"right"``) or take the mean of both one-sided limits
(``side="average"``), which is what a strain gauge sitting exactly on a node should see.

The four element integrals a Kirchhoff plate needs (``∫N N``, ``∫N' N'``, ``∫N'' N''`` and
``∫N'' N``) are given in closed form; :func:`assemble` sums them into sparse global matrices.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

# Compiled (core.bridge._jit), through the package's kernels façade; re-exported: callers use hermite's names.
from ._kernels import line_values, line_values_and_slopes, line_window_average, point_weights  # noqa: F401

if TYPE_CHECKING:  # for annotations; the functions import it, few runs need it
    import scipy.sparse as sp

__all__ = [
    "HermiteMatrices",
    "assemble",
    "basis",
    "check_on_grid",
    "element_coupling",
    "element_curvature",
    "element_mass",
    "element_slope",
    "cumulative_integrals",
    "line_values",
    "line_values_and_slopes",
    "line_window_average",
    "point_weights",
    "locate",
    "matrices",
    "n_dofs",
    "node_dofs",
    "shape_functions",
]

_SIDES = ("left", "right", "average")
# A point this close to a node (as a fraction of the element length) is "on" the node, so that
# x = 3 * (L / n) computed in floating point still finds the node it was meant to hit. The compiled
# element search (core.bridge._jit) has its own copy of this constant.
_NODE_SNAP = 1e-9


def n_dofs(n_el: int) -> int:
    """Number of global DOFs of a grid with ``n_el`` elements: ``2 (n_el + 1)``."""
    return 2 * (int(n_el) + 1)


def node_dofs(node) -> tuple[np.ndarray, np.ndarray]:
    """Global (value, derivative) DOF indices of the given node index/indices."""
    node = np.asarray(node, dtype=np.int64)
    return 2 * node, 2 * node + 1


# ---------------------------------------------------------------------------------------------
# Element matrices (exact, closed form)
# ---------------------------------------------------------------------------------------------


def element_mass(le: float) -> np.ndarray:
    """Consistent element matrix ``∫ N_i N_j dx`` (4×4; units m·[DOF]²).

    Parameters
    ----------
    le : float
        Element length (m).
    """
    L = float(le)
    return (L / 420.0) * np.array(
        [
            [156.0, 22.0 * L, 54.0, -13.0 * L],
            [22.0 * L, 4.0 * L**2, 13.0 * L, -3.0 * L**2],
            [54.0, 13.0 * L, 156.0, -22.0 * L],
            [-13.0 * L, -3.0 * L**2, -22.0 * L, 4.0 * L**2],
        ]
    )


def element_slope(le: float) -> np.ndarray:
    """Element matrix ``∫ N_i' N_j' dx`` (4×4; the geometric-stiffness matrix), ``le`` in m."""
    L = float(le)
    return (1.0 / (30.0 * L)) * np.array(
        [
            [36.0, 3.0 * L, -36.0, 3.0 * L],
            [3.0 * L, 4.0 * L**2, -3.0 * L, -(L**2)],
            [-36.0, -3.0 * L, 36.0, -3.0 * L],
            [3.0 * L, -(L**2), -3.0 * L, 4.0 * L**2],
        ]
    )


def element_curvature(le: float) -> np.ndarray:
    """Element matrix ``∫ N_i'' N_j'' dx`` (4×4; the Euler–Bernoulli bending matrix), ``le`` in m."""
    L = float(le)
    return (1.0 / L**3) * np.array(
        [
            [12.0, 6.0 * L, -12.0, 6.0 * L],
            [6.0 * L, 4.0 * L**2, -6.0 * L, 2.0 * L**2],
            [-12.0, -6.0 * L, 12.0, -6.0 * L],
            [6.0 * L, 2.0 * L**2, -6.0 * L, 4.0 * L**2],
        ]
    )


def element_coupling(le: float) -> np.ndarray:
    """Element matrix ``B[i, j] = ∫ N_i'' N_j dx`` (4×4, not symmetric), ``le`` in m.

    Obtained by parts, ``∫ N_i'' N_j = [N_i' N_j]₀^le − ∫ N_i' N_j'``; the boundary term is
    ``+1`` at ``(i, j) = (4, 3)`` and ``−1`` at ``(2, 1)`` (1-based), because only ``N1`` has a
    value and only ``N2`` a slope at the left end, only ``N3``/``N4`` at the right end.
    """
    L = float(le)
    return (1.0 / (30.0 * L)) * np.array(
        [
            [-36.0, -3.0 * L, 36.0, -3.0 * L],
            [-33.0 * L, -4.0 * L**2, 3.0 * L, L**2],
            [36.0, 3.0 * L, -36.0, 3.0 * L],
            [-3.0 * L, L**2, 33.0 * L, -4.0 * L**2],
        ]
    )


# ---------------------------------------------------------------------------------------------
# Global assembly
# ---------------------------------------------------------------------------------------------


def assemble(element_matrix: np.ndarray, n_el: int) -> sp.csr_matrix:
    """Sum an element matrix, identical for every element, into the global 1-D matrix.

    Parameters
    ----------
    element_matrix : ndarray, shape (4, 4)
        Element matrix in local DOF order (value, slope, value, slope).
    n_el : int
        Number of elements.

    Returns
    -------
    scipy.sparse.csr_matrix, shape (2(n_el+1), 2(n_el+1))
        Element ``e`` is added to the block of rows/columns ``2e .. 2e+3``.
    """
    import scipy.sparse as sp  # lazily: a run on cached modes never needs it
    n_el = int(n_el)
    if n_el < 1:
        raise ValueError(f"n_el must be >= 1, got {n_el}")
    ke = np.asarray(element_matrix, dtype=float)
    start = 2 * np.arange(n_el)
    local = np.arange(4)
    rows = np.broadcast_to(start[:, None, None] + local[None, :, None], (n_el, 4, 4))
    cols = np.broadcast_to(start[:, None, None] + local[None, None, :], (n_el, 4, 4))
    data = np.broadcast_to(ke, (n_el, 4, 4))
    n = n_dofs(n_el)
    # COO -> CSR sums the entries the neighbouring elements share at each node.
    return sp.coo_matrix((data.ravel(), (rows.ravel(), cols.ravel())), shape=(n, n)).tocsr()


class HermiteMatrices(NamedTuple):
    """The four global 1-D matrices of a uniform Hermite grid (sparse CSR).

    Attributes
    ----------
    mass : ``∫ N_i N_j dx``
    slope : ``∫ N_i' N_j' dx``
    curvature : ``∫ N_i'' N_j'' dx``
    coupling : ``∫ N_i'' N_j dx`` (row index carries the second derivative)
    """

    mass: sp.csr_matrix
    slope: sp.csr_matrix
    curvature: sp.csr_matrix
    coupling: sp.csr_matrix


def matrices(length: float, n_el: int) -> HermiteMatrices:
    """Global 1-D Hermite matrices for ``n_el`` equal elements over ``[0, length]`` (m)."""
    le = float(length) / int(n_el)
    return HermiteMatrices(
        mass=assemble(element_mass(le), n_el),
        slope=assemble(element_slope(le), n_el),
        curvature=assemble(element_curvature(le), n_el),
        coupling=assemble(element_coupling(le), n_el),
    )


# ---------------------------------------------------------------------------------------------
# Point evaluation
# ---------------------------------------------------------------------------------------------


def shape_functions(xi, le: float, order: int = 0) -> np.ndarray:
    """Element shape functions (or their x-derivatives) at local coordinates.

    Parameters
    ----------
    xi : array_like, shape (n,)
        Local coordinates ``ξ ∈ [0, 1]``.
    le : float
        Element length (m).
    order : {0, 1, 2, 3}
        Derivative order with respect to ``x`` (not ``ξ``).

    Returns
    -------
    ndarray, shape (n, 4)
        Columns ``N1 .. N4`` (see the module docstring).
    """
    t = np.asarray(xi, dtype=float)
    L = float(le)
    if order == 0:
        t2 = t * t
        t3 = t2 * t
        cols = (1.0 - 3.0 * t2 + 2.0 * t3, L * (t - 2.0 * t2 + t3), 3.0 * t2 - 2.0 * t3, L * (t3 - t2))
    elif order == 1:
        t2 = t * t
        a = 6.0 * (t2 - t) / L
        cols = (a, 1.0 - 4.0 * t + 3.0 * t2, -a, 3.0 * t2 - 2.0 * t)
    elif order == 2:
        a = (12.0 * t - 6.0) / L**2
        cols = (a, (6.0 * t - 4.0) / L, -a, (6.0 * t - 2.0) / L)
    elif order == 3:
        a = np.full_like(t, 12.0 / L**3)
        b = np.full_like(t, 6.0 / L**2)
        cols = (a, b, -a, b)
    else:
        raise ValueError(f"derivative order must be 0, 1, 2 or 3, got {order}")
    return np.stack(cols, axis=-1)


def locate(x, length: float, n_el: int, side: str = "right") -> tuple[np.ndarray, np.ndarray]:
    """Element index and local coordinate of points on the grid.

    Parameters
    ----------
    x : array_like, shape (n,)
        Coordinates (m), within ``[0, length]`` (a relative tolerance of 1e-9 is allowed).
    length : float
        Grid length (m).
    n_el : int
        Number of elements.
    side : {"right", "left"}
        Which element a point lying on an interior node belongs to: ``"right"`` takes the element
        starting at the node, ``"left"`` the one ending there. The end nodes always belong to
        the only element they touch.

    Returns
    -------
    element : ndarray of int, shape (n,)
    xi : ndarray of float, shape (n,)
        Local coordinate in ``[0, 1]``.
    """
    n_el = int(n_el)
    length = float(length)
    x = np.atleast_1d(np.asarray(x, dtype=float))
    check_on_grid(x, length)  # also rejects NaN
    u = x * (n_el / length)  # position in element lengths
    if side == "right":
        el = np.floor(u + _NODE_SNAP)
    elif side == "left":
        el = np.ceil(u - _NODE_SNAP) - 1.0
    else:
        raise ValueError(f"side must be 'left' or 'right' here, got {side!r}")
    el = np.clip(el, 0, n_el - 1).astype(np.int64)
    xi = np.clip(u - el, 0.0, 1.0)
    return el, xi


def basis(x, length: float, n_el: int, order: int = 0, side: str = "right") -> tuple[np.ndarray, np.ndarray]:
    """Global basis functions that are non-zero at the given points, and their values.

    Parameters
    ----------
    x : array_like, shape (n_pts,)
        Coordinates (m) in ``[0, length]``.
    length : float
        Grid length (m).
    n_el : int
        Number of elements.
    order : {0, 1, 2, 3}
        Derivative order with respect to ``x``; values have units ``[DOF]/m^order``.
    side : {"right", "left", "average"}
        Element used for a point on an interior node (see :func:`locate`). Orders 0 and 1 are
        continuous, so the choice only matters for ``order >= 2``. ``"average"`` returns the
        mean of both one-sided limits as eight columns: the left element's four, then the right
        element's four. At an interior node both halves carry weight ½; elsewhere (one element
        only) the right half carries the full value and the left half is zero.

    Returns
    -------
    dofs : ndarray of int, shape (n_pts, 4) or (n_pts, 8) for ``side="average"``
        Global DOF indices (``2i`` value, ``2i+1`` derivative at node ``i``). Indices may repeat
        within a row for ``"average"``; the contributions are meant to be summed.
    values : ndarray of float, same shape
        Basis-function values (or derivatives) at the points: the interpolant of a DOF vector
        ``u`` is ``(values * u[dofs]).sum(axis=1)``.
    """
    le = float(length) / int(n_el)
    if side == "average":
        d_left, v_left = basis(x, length, n_el, order, side="left")
        d_right, v_right = basis(x, length, n_el, order, side="right")
        # Off the nodes both sides pick the same element: give the right half full weight and zero
        # the left half, so that callers building sparse matrices can drop the zeros.
        on_node = (d_left[:, 0] != d_right[:, 0])[:, None]
        v_left = np.where(on_node, 0.5 * v_left, 0.0)
        v_right = np.where(on_node, 0.5 * v_right, v_right)
        return np.concatenate([d_left, d_right], axis=1), np.concatenate([v_left, v_right], axis=1)
    el, xi = locate(x, length, n_el, side)
    dofs = 2 * el[:, None] + np.arange(4)[None, :]
    return dofs, shape_functions(xi, le, order)


# ---------------------------------------------------------------------------------------------
# Fields along x (the compiled evaluation is in core.bridge._jit: line_values,
# line_values_and_slopes, line_window_average, point_weights)
# ---------------------------------------------------------------------------------------------


def check_on_grid(x: np.ndarray, length: float) -> None:
    """The ValueError :func:`locate` raises for points off ``[0, length]`` (NaN included), without locating them."""
    if x.size:
        tol = _NODE_SNAP * float(length)
        lo, hi = float(np.min(x)), float(np.max(x))
        if not (lo >= -tol and hi <= length + tol):
            raise ValueError(f"points must lie within [0, {length}] m; got range [{lo}, {hi}]")


def cumulative_integrals(coef: np.ndarray, length: float, n_el: int) -> np.ndarray:
    """``∫_0^{x_i}`` of each field ``coef`` (n_dofs, k) at the nodes, shape (n_el + 1, k)."""
    le = length / n_el
    v0, s0, v1, s1 = (coef[2 * np.arange(n_el) + r] for r in range(4))
    per_element = le * (0.5 * (v0 + v1) + (le / 12.0) * (s0 - s1))  # exact ∫ of the element's cubic
    return np.vstack([np.zeros((1, coef.shape[1])), np.cumsum(per_element, axis=0)])
