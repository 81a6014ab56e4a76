"""A beam meshed with cubic Hermite elements on any nodes: its matrices, modes and exact static lines.

The elements are those of :mod:`core.bridge.hermite` (DOFs ``2i`` value, ``2i + 1`` slope at node
``i``), of lengths that may differ, each with one EI, so that a softened zone's edges are nodes.
:class:`BeamMesh` assembles

``K = Σ_e EI_e · ∫N''N'' + diag(springs)``,  ``M = μ · Σ_e ∫N N``

on the kept DOFs (a rigid bearing removes its end's value DOF, a clamp its slope DOF), solves the
modes and static loads, and evaluates fields at points.

Static influence lines (:class:`BeamStaticLine`) are exact: on an element of uniform EI the cubic
shape functions are the homogeneous solutions of ``EI w'''' = 0``, so the FE nodal values under the
consistent load of a point load are the exact ones (the consistent load is the clamped element's
fixed-end reactions), and inside the loaded element the exact line is the Hermite interpolant of the
nodal values plus the clamped–clamped element's own Green's function (:func:`clamped_green`). A
mesh with nodes only at the ends and the zone's edges (:func:`static_nodes`) gives them with the
round-off of a system of at most 8 DOFs (≈ 1e-15).
"""
from __future__ import annotations

import math

import numpy as np

from . import hermite
from .deck import on_deck
from .restraint import Restraint, kept_dofs

__all__ = ["BeamMesh", "BeamStaticLine", "clamped_green", "modal_nodes", "static_nodes"]

#: Free-DOF count up to which the eigenproblem is solved densely (else shift-invert Lanczos).
DENSE_MAX_DOFS = 400
# A point this close to a node (relative to the span) is on it.
_SNAP = 1e-12


def _zone_edges(length: float, restraint: Restraint) -> list[float]:
    zone = restraint.zone
    if zone is None:
        return []
    return [u for u in (float(zone.start_m), min(float(zone.end_m), length)) if _SNAP * length < u < length * (1 - _SNAP)]


def static_nodes(length: float, restraint: Restraint) -> np.ndarray:
    """Nodes of the exact static lines: the ends and the zone's edges (one to three elements)."""
    return np.array([0.0, *_zone_edges(length, restraint), length])


def modal_nodes(length: float, n_el: int, restraint: Restraint) -> np.ndarray:
    """``n_el`` equal elements, the node nearest each zone edge moved onto it (elements of ½ to 1½ h)."""
    nodes = np.linspace(0.0, length, int(n_el) + 1)
    for edge in _zone_edges(length, restraint):
        i = int(np.clip(np.rint(edge / length * n_el), 1, n_el - 1))
        nodes[i] = edge
    return nodes


def clamped_green(x: np.ndarray, a: np.ndarray, h: float, order: int) -> np.ndarray:
    """Deflection (``order`` 0) or curvature ``∂²/∂x²`` (2) at local ``x`` of a clamped–clamped beam of
    length ``h`` and unit EI under a unit load at local ``a`` (to be divided by EI; m³ and m).

    For ``x ≤ a`` with ``b = h − a``: ``g = b² x² (3ah − (3a + b) x) / (6h³)`` and
    ``g'' = b² (ah − (3a + b) x) / h³``; for ``x > a`` the same with ``x → h − x``, ``a → h − a``.
    """
    left = x <= a
    xl = np.where(left, x, h - x)
    al = np.where(left, a, h - a)
    bl = h - al
    if order == 0:
        return bl**2 * xl**2 * (3.0 * al * h - (3.0 * al + bl) * xl) / (6.0 * h**3)
    return bl**2 * (al * h - (3.0 * al + bl) * xl) / h**3


class BeamMesh:
    """The FE system of a beam spec on given nodes.

    Attributes
    ----------
    nodes, le : ndarray
        Node positions and element lengths (m).
    element_ei : ndarray
        EI of each element (N·m²): the zone's factor where the element's midpoint lies in the zone.
    free : ndarray of int
        Kept DOFs, the order of ``K`` and ``M``.
    K, M : ndarray
        Stiffness (N/m for value DOFs) and consistent mass (kg) on the kept DOFs.
    scale : ndarray
        1 on value DOFs, a node's longer adjacent element on slope DOFs: ``S K S`` and ``S M S``
        have every DOF in metres (entries of one order per kind: accurate factorisations).
    """

    def __init__(self, spec, restraint: Restraint, nodes: np.ndarray):
        self.nodes = np.asarray(nodes, dtype=float)
        self.length = float(self.nodes[-1])
        self.le = np.diff(self.nodes)
        n_el = self.le.size
        zone = restraint.zone
        mid = 0.5 * (self.nodes[:-1] + self.nodes[1:])
        self.element_ei = float(spec.flexural_rigidity_nm2) * (np.ones(n_el) if zone is None else zone.weight(mid))
        self.n_dofs = hermite.n_dofs(n_el)
        k = np.diag(restraint.end_springs(self.n_dofs))
        m = np.zeros((self.n_dofs, self.n_dofs))
        mu = float(spec.mass_per_length_kg_m)
        for e in range(n_el):
            block = slice(2 * e, 2 * e + 4)
            k[block, block] += self.element_ei[e] * hermite.element_curvature(self.le[e])
            m[block, block] += mu * hermite.element_mass(self.le[e])
        self.free = kept_dofs(n_el, *(math.isinf(v) for v in restraint.bearing + restraint.rotational))
        self.K = np.ascontiguousarray(k[np.ix_(self.free, self.free)])
        self.M = np.ascontiguousarray(m[np.ix_(self.free, self.free)])
        node_length = np.maximum(np.r_[self.le, 0.0], np.r_[0.0, self.le])
        self.scale = np.where(self.free % 2 == 1, node_length[self.free // 2], 1.0)
        self._factor = None

    # -- evaluation ----------------------------------------------------------------------------

    def locate(self, x, side: str = "right") -> tuple[np.ndarray, np.ndarray]:
        """Element and local coordinate ``ξ ∈ [0, 1]`` of points in ``[0, L]`` (checked); a point on an
        interior node belongs to the element on its ``side``."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        hermite.check_on_grid(x, self.length)
        x = np.clip(x, 0.0, self.length)
        snap = _SNAP * self.length
        if side == "right":
            e = np.searchsorted(self.nodes, x + snap, side="right") - 1
        else:
            e = np.searchsorted(self.nodes, x - snap, side="left") - 1
        e = np.clip(e, 0, self.le.size - 1)
        return e, np.clip((x - self.nodes[e]) / self.le[e], 0.0, 1.0)

    def basis(self, e: np.ndarray, xi: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
        """DOFs (n, 4) and values (n, 4) of the shape functions (``order``-th x-derivative) at points."""
        le = self.le[e][:, None]
        vals = hermite.shape_functions(xi, 1.0, order) * np.where(np.arange(4) % 2 == 1, le, 1.0) / le**order
        return 2 * e[:, None] + np.arange(4)[None, :], vals

    def values(self, coef: np.ndarray, x, order: int = 0) -> np.ndarray:
        """Fields ``coef`` (n_dofs, k) or their x-derivatives at points, (n_points, k); a curvature at an
        interior node is the mean of both elements' values."""
        sides = ("left", "right") if order == 2 else ("right",)
        out = 0.0
        for side in sides:
            dofs, vals = self.basis(*self.locate(x, side), order)
            out = out + np.einsum("pk,pkj->pj", vals, coef[dofs])
        return out / len(sides)

    # -- solves --------------------------------------------------------------------------------

    def solve(self, load: np.ndarray) -> np.ndarray:
        """``K⁻¹ f`` for a load vector on all DOFs (N, N·m), as all-DOF coefficients (m, rad)."""
        import scipy.linalg

        if self._factor is None:
            self._factor = scipy.linalg.cho_factor(self.K * np.outer(self.scale, self.scale))
        u = np.zeros(self.n_dofs)
        rhs = self.scale * np.asarray(load, dtype=float)[self.free]
        u[self.free] = self.scale * scipy.linalg.cho_solve(self._factor, rhs)
        return u

    def eigen(self, n_modes: int) -> tuple[np.ndarray, np.ndarray]:
        """The lowest ``n_modes`` eigenpairs ``(ω², φ)`` of ``K φ = ω² M φ`` on all DOFs, mass-normalised,
        each signed so that its first nodal deflection from ``x = 0`` above 1e-6 of its largest is positive."""
        import scipy.linalg

        n, ss = self.free.size, np.outer(self.scale, self.scale)
        if n <= DENSE_MAX_DOFS:
            # A dense solver's eigenvalues are accurate relative to the largest one, so solve the inverse
            # problem S M S ψ = (1/ω²) S K S ψ for its largest values (the lowest modes, to ≈ 1e-15 · j⁴).
            mu, psi = scipy.linalg.eigh(self.M * ss, self.K * ss, subset_by_index=[n - n_modes, n - 1], driver="gvx")
            omega2, psi = 1.0 / mu[::-1], psi[:, ::-1]
        else:
            import scipy.sparse as sp
            import scipy.sparse.linalg as spla

            k = sp.csc_matrix(self.K * ss)
            lu = spla.splu(k)
            op_inv = spla.LinearOperator(k.shape, matvec=lu.solve, dtype=float)
            v0 = np.random.default_rng(12345).standard_normal(n)  # reproducible
            ncv = min(n - 1, max(2 * n_modes + 1, n_modes + 20))
            omega2, psi = spla.eigsh(k, k=n_modes, M=sp.csc_matrix(self.M * ss), sigma=0.0, which="LM",
                                     OPinv=op_inv, v0=v0, ncv=ncv)
            order = np.argsort(omega2)
            omega2, psi = omega2[order], psi[:, order]
        if not np.all(omega2 > 0.0):
            raise RuntimeError(f"beam eigen-solution has non-positive eigenvalues: {omega2[:3]}")
        phi = psi * self.scale[:, None]
        phi /= np.sqrt(np.einsum("ij,ij->j", phi, self.M @ phi))
        full = np.zeros((self.n_dofs, n_modes))
        full[self.free] = phi
        w = full[::2]
        first = np.argmax(np.abs(w) >= 1e-6 * np.abs(w).max(axis=0), axis=0)
        return omega2, full * np.sign(w[first, np.arange(n_modes)])


class BeamStaticLine:
    """The static influence line of a station: a callable of load positions (m), zero off the deck.

    Deflection (m/N) by Maxwell–Betti: the deflection line under a unit load at the station. Strain
    (1/N): ``−c ∂²w/∂x²`` at the station per unit load, exact (the mean of both sides on an interior
    node, where a zone edge makes it jump), or by the three-node formula with spacing
    ``three_node_spacing``. Exact on a mesh whose elements each have one EI (module docstring).
    """

    def __init__(self, mesh: BeamMesh, xs: float, response: str, bottom_fibre: float | None,
                 three_node_spacing: float | None):
        self.mesh, self.xs, self.response = mesh, float(xs), response
        self.length = mesh.length
        c = None if bottom_fibre is None else float(bottom_fibre)
        if response == "deflection":
            terms = [(self.xs, 0, 1.0)]
        elif three_node_spacing is None:
            terms = [(self.xs, 2, -c)]
        else:
            s = float(three_node_spacing)
            lo, hi = (min(max(self.xs + d, 0.0), self.length) for d in (-s, s))
            terms = [(lo, 0, -c / s**2), (self.xs, 0, 2.0 * c / s**2), (hi, 0, -c / s**2)]
        # each term on each side of its point: (element, local x (m), order, weight, K⁻¹ N^(order))
        self._parts = []
        for xp, order, weight in terms:
            located = [mesh.locate(xp, side) for side in (("left", "right") if order == 2 else ("right",))]
            if len({int(e[0]) for e, _ in located}) == 1:
                located = located[:1]
            for e, xi in located:
                dofs, vals = mesh.basis(e, xi, order)
                rhs = np.zeros(mesh.n_dofs)
                np.add.at(rhs, dofs[0], vals[0])
                self._parts.append((int(e[0]), float(xi[0] * mesh.le[e[0]]), order, weight / len(located),
                                    mesh.solve(rhs)))

    def __call__(self, x: np.ndarray, y: np.ndarray | None = None) -> np.ndarray:
        mesh = self.mesh
        x = np.atleast_1d(np.asarray(x, dtype=float))
        inside = on_deck(x, None, self.length, 0.0)
        el, xi = mesh.locate(np.clip(x, 0.0, self.length))
        dofs, vals = mesh.basis(el, xi, 0)
        out = np.zeros(x.size)
        for e, x_local, order, weight, u in self._parts:
            values = np.einsum("pk,pk->p", vals, u[dofs])
            same = el == e
            if same.any():  # the loaded element's own (clamped–clamped) part of the exact line
                h = mesh.le[e]
                values[same] += clamped_green(np.full(int(same.sum()), x_local), xi[same] * h, h, order) / mesh.element_ei[e]
            out += weight * values
        return np.where(inside, out, 0.0)
