"""Kirchhoff plate finite-element model of a slab deck, solved for its modes.

Element
-------
The deck is meshed with ``nx × ny`` equal rectangles of the **Bogner–Fox–Schmit** (BFS) type: the
bicubic Hermite rectangle whose nodal DOFs are ``w, ∂w/∂x, ∂w/∂y, ∂²w/∂x∂y`` (deflection downward
positive, m; slopes; twist, 1/m). It was chosen because

* it is **C¹-conforming**: deflection and both slopes are continuous across element edges, so the
  Kirchhoff bending energy is evaluated exactly and convergence is monotone from above, with
  eigenvalue errors of order ``h⁴``;
* the curvature ``∂²w/∂x²`` — hence the bottom-fibre strain a gauge measures — is defined inside
  every element directly from the element's own shape functions, with no smoothing or nodal
  averaging (only at element boundaries along x is it discontinuous; there the mean of the two
  one-sided limits is used);
* on a uniform structured mesh of a rectangular slab its shape functions are products
  ``X_a(x) · Y_b(y)`` of 1-D cubic Hermite functions (:mod:`core.hermite`), so the global matrices
  are **exact Kronecker products** of 1-D matrices — no element loop, assembled in milliseconds:

  ``M = ρh · Mx ⊗ My``
  ``K = D · (Cx ⊗ My + Mx ⊗ Cy + ν (Bx ⊗ Byᵀ + Bxᵀ ⊗ By) + 2 (1 − ν) Gx ⊗ Gy)``

  with ``M = ∫N N``, ``G = ∫N' N'``, ``C = ∫N'' N''``, ``B[i, j] = ∫N_i'' N_j`` per direction and
  ``D = E h³ / (12 (1 − ν²))``. The Kronecker index of DOF ``(a, b)`` is ``a · n_y_dofs + b``.

Boundary conditions
-------------------
A simply supported edge ``x = const`` removes the x-direction "value" DOF at that node column,
i.e. every 2-D DOF ``(a, b)`` with ``a`` the node's value index: that kills ``w`` and ``∂w/∂y``
along the edge and leaves ``∂w/∂x`` and the twist free. Free edges are natural (nothing removed).
Because the kept DOFs form a Cartesian product of kept 1-D DOFs, the 1-D matrices are reduced
first and then Kronecker-multiplied.

* ``"ss-free"`` (default): simply supported at ``x = 0`` and ``x = L``, long edges ``y = 0, W``
  free — a one-span slab bridge.
* ``"ss-all"``: all four edges simply supported (Navier plate; used for verification).
"""
from __future__ import annotations

import dataclasses
import logging
import math
import numbers
import time
from typing import TYPE_CHECKING, Mapping

import numpy as np

if TYPE_CHECKING:  # for annotations; the functions import it, few runs need it
    import scipy.sparse as sp

from core import contact, hermite
from core.bridge.base import ModalModel
from core.stations import EDGE_TOL, on_deck, point_on_deck

__all__ = ["PlateFE", "PlateField", "PlateModel", "PlateSpec", "SUPPORTS"]

log = logging.getLogger(__name__)

SUPPORTS = ("ss-free", "ss-all")

# Free-DOF count up to which the eigenproblem is solved densely (LAPACK) instead of with ARPACK;
# measured break-even for 20 modes is ~300 DOFs (a 12×8 mesh).
_DENSE_MAX_DOFS = 300


# ---------------------------------------------------------------------------------------------
# Specification
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class PlateSpec:
    """Geometry, material and mesh of a rectangular Kirchhoff slab.

    Parameters
    ----------
    length_m : float
        Span ``L`` along x (m).
    width_m : float
        Width ``W`` along y (m).
    thickness_m : float
        Slab thickness ``h`` (m).
    density_kg_m3 : float
        Mass density ``ρ`` (kg/m³).
    elastic_modulus_pa : float
        Young's modulus ``E`` (Pa).
    poisson_ratio : float
        Poisson's ratio ``ν`` (−), ``−1 < ν < 0.5``.
    damping_ratio : float
        Modal damping ratio applied to every mode (fraction of critical).
    n_modes : int
        Number of modes to keep.
    nx, ny : int
        Number of elements along x and y.
    supports : {"ss-free", "ss-all"}
        Edge conditions (see the module docstring).
    """

    length_m: float
    width_m: float
    thickness_m: float
    density_kg_m3: float
    elastic_modulus_pa: float
    poisson_ratio: float
    damping_ratio: float
    n_modes: int
    nx: int
    ny: int
    supports: str = "ss-free"

    def __post_init__(self):
        def real(name):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
                raise ValueError(f"{name}: must be a finite number, got {value!r}")
            return float(value)

        for name in ("length_m", "width_m", "thickness_m", "density_kg_m3", "elastic_modulus_pa"):
            if not real(name) > 0.0:
                raise ValueError(f"{name}: must be positive, got {getattr(self, name)!r}")
        if not -1.0 < real("poisson_ratio") < 0.5:
            raise ValueError(f"poisson_ratio: must lie in (-1, 0.5), got {self.poisson_ratio!r}")
        if not 0.0 <= real("damping_ratio") < 1.0:
            raise ValueError(f"damping_ratio: must lie in [0, 1), got {self.damping_ratio!r}")
        for name in ("n_modes", "nx", "ny"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
                raise ValueError(f"{name}: must be a positive integer, got {value!r}")
        if self.supports not in SUPPORTS:
            raise ValueError(f"supports: must be one of {SUPPORTS}, got {self.supports!r}")
        # x = 0 and x = L are simply supported in every support case.
        n_free = _free_1d(self.nx, True).size * _free_1d(self.ny, self.supports == "ss-all").size
        if self.n_modes >= n_free - 1:
            raise ValueError(
                f"n_modes: {self.n_modes} modes need a finer mesh than {self.nx}×{self.ny} "
                f"({n_free} free DOFs); use n_modes < {n_free - 1}"
            )

    @property
    def flexural_rigidity(self) -> float:
        """Plate bending stiffness ``D = E h³ / (12 (1 − ν²))`` (N·m)."""
        return self.elastic_modulus_pa * self.thickness_m**3 / (12.0 * (1.0 - self.poisson_ratio**2))

    @property
    def mass_per_area(self) -> float:
        """Areal mass ``ρ h`` (kg/m²)."""
        return self.density_kg_m3 * self.thickness_m

    @property
    def element_size_m(self) -> tuple[float, float]:
        """Element size ``(L / nx, W / ny)`` (m)."""
        return self.length_m / self.nx, self.width_m / self.ny

    def build(self) -> "PlateModel":
        """Assemble the FE system and solve for the lowest ``n_modes`` modes."""
        t0 = time.perf_counter()
        fe = PlateFE(self)
        omega2, phi_free = fe.eigen(self.n_modes)
        coefficients = fe.expand(phi_free).T.reshape(self.n_modes, fe.n_x_dofs, fe.n_y_dofs)
        model = PlateModel(self, np.sqrt(omega2) / (2.0 * np.pi), coefficients, fe=fe)
        log.debug(
            "plate %dx%d (%s), %d free DOFs, %d modes %.3f..%.3f Hz in %.3f s",
            self.nx, self.ny, self.supports, fe.n_free, self.n_modes,
            model.frequencies_hz[0], model.frequencies_hz[-1], time.perf_counter() - t0,
        )
        return model


def _free_dofs(spec: PlateSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Kept 1-D DOFs along x and y, and the full-DOF index of each free 2-D DOF (the FE order)."""
    free_x = _free_1d(spec.nx, True)
    free_y = _free_1d(spec.ny, spec.supports == "ss-all")
    return free_x, free_y, (free_x[:, None] * hermite.n_dofs(spec.ny) + free_y[None, :]).ravel()


def _free_1d(n_el: int, supported_ends: bool) -> np.ndarray:
    """Kept 1-D DOF indices: a simple support at both ends removes the end nodes' value DOFs."""
    n = hermite.n_dofs(n_el)
    keep = np.ones(n, dtype=bool)
    if supported_ends:
        keep[0] = False
        keep[n - 2] = False
    return np.flatnonzero(keep)


# ---------------------------------------------------------------------------------------------
# Point evaluation shared by the FE system and the modal model
# ---------------------------------------------------------------------------------------------


def _points(x, y) -> tuple[np.ndarray, np.ndarray]:
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    return np.ravel(x), np.ravel(y)


def _interpolation(spec: PlateSpec, x, y, dx_order: int, dy_order: int) -> sp.csr_matrix:
    """Sparse matrix mapping full 2-D DOF vectors to field values at points.

    Row ``p`` holds the 16 tensor-product basis values ``X_a(x_p) · Y_b(y_p)`` at columns
    ``a · n_y_dofs + b``. A second derivative is discontinuous across element boundaries; for a
    point on one, the row holds the mean of both elements' values (32 entries; 64 at a mesh node
    when both directions are differentiated twice).
    """
    import scipy.sparse as sp  # lazily: a run on cached modes never needs it
    if dx_order not in (0, 1, 2) or dy_order not in (0, 1, 2):
        raise ValueError(f"derivative orders must be 0, 1 or 2, got dx={dx_order}, dy={dy_order}")
    x, y = _points(x, y)
    n_y_dofs = hermite.n_dofs(spec.ny)
    n_full = hermite.n_dofs(spec.nx) * n_y_dofs

    def tensor(xp, yp, x_side, y_side, weight):
        ix, vx = hermite.basis(xp, spec.length_m, spec.nx, dx_order, side=x_side)
        iy, vy = hermite.basis(yp, spec.width_m, spec.ny, dy_order, side=y_side)
        cols = (ix[:, :, None] * n_y_dofs + iy[:, None, :]).reshape(xp.size, 16)
        vals = (vx[:, :, None] * vy[:, None, :]).reshape(xp.size, 16)
        if weight is not None:
            vals *= weight[:, None]
        return cols, vals

    def csr(rows, cols, vals):
        counts = np.bincount(rows, minlength=x.size) * 16
        indptr = np.concatenate([[0], np.cumsum(counts)])
        return sp.csr_matrix((vals.ravel(), cols.ravel(), indptr), shape=(x.size, n_full))

    # Only the few points sitting exactly on element boundaries need the two-sided mean, so the
    # common case stays at 16 entries per row and the left-hand limits are added separately.
    on_x = _on_interior_node(x, spec.length_m, spec.nx) if dx_order >= 2 else np.zeros(x.size, bool)
    on_y = _on_interior_node(y, spec.width_m, spec.ny) if dy_order >= 2 else np.zeros(x.size, bool)
    weight = None
    if on_x.any() or on_y.any():
        weight = np.where(on_x, 0.5, 1.0) * np.where(on_y, 0.5, 1.0)
    cols, vals = tensor(x, y, "right", "right", weight)
    indptr = np.arange(0, 16 * x.size + 1, 16, dtype=np.int64)
    out = sp.csr_matrix((vals.ravel(), cols.ravel(), indptr), shape=(x.size, n_full))
    for x_side, y_side, mask in (
        ("left", "right", on_x),
        ("right", "left", on_y),
        ("left", "left", on_x & on_y),
    ):
        if mask.any():
            rows = np.flatnonzero(mask)
            c, v = tensor(x[rows], y[rows], x_side, y_side, weight[rows])
            out = out + csr(rows, c, v)
    return out


def _on_interior_node(u: np.ndarray, length: float, n_el: int) -> np.ndarray:
    """Points where the left and right elements of :func:`hermite.locate` differ."""
    return hermite.locate(u, length, n_el, "left")[0] != hermite.locate(u, length, n_el, "right")[0]


# ---------------------------------------------------------------------------------------------
# FE system
# ---------------------------------------------------------------------------------------------


class PlateFE:
    """Assembled BFS plate system on the free (unconstrained) DOFs.

    Cheap to build (Kronecker products of 1-D matrices); used for the eigen-solution and for later
    static solves (influence surfaces).

    Attributes
    ----------
    spec : PlateSpec
    n_x_dofs, n_y_dofs : int
        1-D DOF counts ``2 (nx + 1)``, ``2 (ny + 1)``; full 2-D DOF ``(a, b)`` has index
        ``a · n_y_dofs + b``.
    n_full, n_free : int
        Number of all and of unconstrained 2-D DOFs.
    free : ndarray of int, shape (n_free,)
        Full-DOF index of each free DOF, in the order of ``K`` and ``M``.
    K : scipy.sparse.csc_matrix, shape (n_free, n_free)
        Stiffness (N/m for deflection DOFs).
    M : scipy.sparse.csc_matrix, shape (n_free, n_free)
        Consistent mass (kg for deflection DOFs).
    """

    def __init__(self, spec: PlateSpec):
        import scipy.sparse as sp  # lazily: a run on cached modes never needs it
        self.spec = spec
        self.n_x_dofs = hermite.n_dofs(spec.nx)
        self.n_y_dofs = hermite.n_dofs(spec.ny)
        self.n_full = self.n_x_dofs * self.n_y_dofs
        free_x, free_y, self.free = _free_dofs(spec)
        self.n_free = self.free.size

        hx = hermite.matrices(spec.length_m, spec.nx)
        hy = hermite.matrices(spec.width_m, spec.ny)
        # The kept DOFs are a Cartesian product, so reducing the 1-D factors then taking Kronecker
        # products gives exactly the reduced 2-D matrices, in the order of ``self.free``.
        rx = [m[free_x][:, free_x] for m in hx]
        ry = [m[free_y][:, free_y] for m in hy]
        mx, gx, cx, bx = rx
        my, gy, cy, by = ry
        nu = spec.poisson_ratio
        bending = (
            sp.kron(cx, my)
            + sp.kron(mx, cy)
            + nu * (sp.kron(bx, by.T) + sp.kron(bx.T, by))
            + (2.0 * (1.0 - nu)) * sp.kron(gx, gy)
        )
        self.K = (spec.flexural_rigidity * bending).tocsc()
        self.M = (spec.mass_per_area * sp.kron(mx, my)).tocsc()
        self._full_to_free = np.full(self.n_full, -1, dtype=np.int64)
        self._full_to_free[self.free] = np.arange(self.n_free)
        self._static_lu = None

    # -- eigen-solution ------------------------------------------------------------------------

    def eigen(self, n_modes: int) -> tuple[np.ndarray, np.ndarray]:
        """Lowest ``n_modes`` eigenpairs of ``K φ = ω² M φ``.

        Returns
        -------
        omega2 : ndarray, shape (n_modes,)
            Squared circular frequencies (rad²/s²), ascending.
        phi : ndarray, shape (n_free, n_modes)
            Mass-normalised (``Φᵀ M Φ = I``) mode shapes on the free DOFs, each signed so that its
            largest deflection DOF is positive.
        """
        n_modes = int(n_modes)
        if not 1 <= n_modes < self.n_free - 1:
            raise ValueError(f"n_modes: need 1 <= n_modes < {self.n_free - 1} on this mesh, got {n_modes}")
        # Imported here: a run with its modes and static fields cached never needs them.
        import scipy.linalg
        import scipy.sparse.linalg as spla

        if self.n_free <= _DENSE_MAX_DOFS or 2 * n_modes + 1 >= self.n_free:
            # Small systems (or most of the spectrum wanted): LAPACK's dense solver is both faster
            # than ARPACK here and free of its convergence trouble when k approaches n.
            omega2, phi = scipy.linalg.eigh(
                self.K.toarray(), self.M.toarray(), subset_by_index=[0, n_modes - 1], driver="gvx"
            )
        else:
            # K is positive definite for both support cases (no rigid-body motion), so
            # shift-invert about σ = 0 needs one sparse LU of K and converges fastest on the
            # lowest modes.
            lu = self._lu()
            op_inv = spla.LinearOperator(self.K.shape, matvec=lu.solve, dtype=float)
            # A fixed start vector makes the result reproducible run to run.
            v0 = np.random.default_rng(12345).standard_normal(self.n_free)
            ncv = min(self.n_free - 1, max(2 * n_modes + 1, n_modes + 20))
            omega2, phi = spla.eigsh(
                self.K, k=n_modes, M=self.M, sigma=0.0, which="LM", OPinv=op_inv, v0=v0, ncv=ncv
            )
        order = np.argsort(omega2)
        omega2, phi = omega2[order], phi[:, order]
        if not np.all(omega2 > 0.0):
            raise RuntimeError(f"plate eigen-solution has non-positive eigenvalues: {omega2[:3]}")
        # ARPACK's shift-invert vectors are M-orthonormal already; renormalise to full precision.
        phi = phi / np.sqrt(np.einsum("ij,ij->j", phi, self.M @ phi))
        phi *= self._signs(phi)
        return omega2, phi

    def _signs(self, phi: np.ndarray) -> np.ndarray:
        # The largest deflection DOF is made positive. Symmetric modes have equal peaks at mirror
        # nodes, so take the first DOF within a relative 1e-6 of the peak to be immune to noise.
        full = self.expand(phi)
        w = full.reshape(self.n_x_dofs, self.n_y_dofs, -1)[::2, ::2].reshape(-1, phi.shape[1])
        mag = np.abs(w)
        first = np.argmax(mag >= (1.0 - 1e-6) * mag.max(axis=0), axis=0)
        s = np.sign(w[first, np.arange(w.shape[1])])
        s[s == 0] = 1.0
        return s

    def _lu(self):
        if self._static_lu is None:
            import scipy.sparse.linalg as spla

            # K is symmetric: a minimum-degree ordering on A+Aᵀ and no off-diagonal pivoting keep
            # the fill (and the factorisation time) near that of a Cholesky factor.
            self._static_lu = spla.splu(self.K, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                        options={"SymmetricMode": True})
        return self._static_lu

    # -- static solves and evaluation ----------------------------------------------------------

    def expand(self, free_vector: np.ndarray) -> np.ndarray:
        """Full DOF vector(s) with zeros at the constrained DOFs; shape (n_full,) or (n_full, k)."""
        free_vector = np.asarray(free_vector, dtype=float)
        out = np.zeros((self.n_full,) + free_vector.shape[1:])
        out[self.free] = free_vector
        return out

    def interpolation_matrix(self, x, y, dx_order: int = 0, dy_order: int = 0) -> sp.csr_matrix:
        """Sparse ``(n_points, n_free)`` matrix giving the field (or a derivative) at points.

        Second derivatives at element boundaries are the mean of the two one-sided limits.
        """
        import scipy.sparse as sp  # lazily: a run on cached modes never needs it
        s = _interpolation(self.spec, x, y, dx_order, dy_order)
        cols = self._full_to_free[s.indices]
        data = np.where(cols >= 0, s.data, 0.0)  # constrained DOFs contribute nothing
        out = sp.csr_matrix((data, np.maximum(cols, 0), s.indptr), shape=(s.shape[0], self.n_free))
        out.sum_duplicates()
        out.eliminate_zeros()
        return out

    def point_load_vector(self, x, y, force_n: float = 1.0) -> np.ndarray:
        """Consistent nodal load of downward point load(s) ``force_n`` (N) at ``(x, y)`` (m).

        Returns
        -------
        ndarray, shape (n_free,) for a single point, else (n_free, n_points)
        """
        s = self.interpolation_matrix(x, y)
        f = force_n * s.T.toarray()
        return f[:, 0] if np.ndim(x) == 0 and np.ndim(y) == 0 else f

    def solve_static(self, load: np.ndarray) -> np.ndarray:
        """Static deflection DOFs ``K⁻¹ f`` for load vector(s) ``f`` on the free DOFs (N → m)."""
        return self._lu().solve(np.asarray(load, dtype=float))

    def evaluate(self, dof_vector: np.ndarray, x, y, dx_order: int = 0) -> np.ndarray:
        """Field of free-DOF vector(s) at points, or its ``dx_order``-th x-derivative.

        Parameters
        ----------
        dof_vector : ndarray, shape (n_free,) or (n_free, k)
        x, y : array_like, broadcastable
            Deck coordinates (m).
        dx_order : {0, 1, 2}

        Returns
        -------
        ndarray, shape (n_points,) or (n_points, k)
        """
        return self.interpolation_matrix(x, y, dx_order) @ np.asarray(dof_vector, dtype=float)


# ---------------------------------------------------------------------------------------------
# Modal model
# ---------------------------------------------------------------------------------------------


class PlateModel(ModalModel):
    """Modes of a BFS plate, evaluable anywhere on the deck with the element shape functions.

    Parameters
    ----------
    spec : PlateSpec
    frequencies_hz : array_like, shape (n_modes,)
        Natural frequencies (Hz), ascending.
    coefficients : array_like, shape (n_modes, 2(nx+1), 2(ny+1))
        Mass-normalised mode coefficients on the full tensor DOF grid: entry ``[j, a, b]``
        multiplies ``X_a(x) Y_b(y)``; constrained DOFs are zero. ``[j, 2i, 2k]`` is the deflection
        at node ``(i, k)`` (m per unit modal coordinate).
    fe : PlateFE, optional
        The FE system, if already built; otherwise built on first access of :attr:`fe`.
    """

    def __init__(self, spec: PlateSpec, frequencies_hz, coefficients, fe: PlateFE | None = None):
        self.spec = spec
        self.frequencies_hz = np.asarray(frequencies_hz, dtype=float).copy()
        coefficients = np.asarray(coefficients, dtype=float)
        shape = (self.frequencies_hz.size, hermite.n_dofs(spec.nx), hermite.n_dofs(spec.ny))
        if coefficients.shape != shape:
            raise ValueError(f"coefficients: expected shape {shape} for this spec, got {coefficients.shape}")
        self.coefficients = coefficients.copy()
        self.damping_ratios = np.full(self.frequencies_hz.size, float(spec.damping_ratio))
        self.length_m = float(spec.length_m)
        self.width_m = float(spec.width_m)
        self.bottom_fibre_m = 0.5 * float(spec.thickness_m)
        # (n_full, n_modes), C-contiguous: the layout a CSR × dense product reads fastest.
        self._phi_full = np.ascontiguousarray(self.coefficients.reshape(shape[0], -1).T)
        self._fe = fe

    @property
    def fe(self) -> PlateFE:
        """The FE system (K, M, loads, static solves), built from the spec on first use."""
        if self._fe is None:
            self._fe = PlateFE(self.spec)
        return self._fe

    @property
    def default_strain_spacing_m(self) -> float:
        """Element length along x (m): the node spacing of the mesh."""
        return self.length_m / self.spec.nx

    def shapes(self, x, y, dx_order: int = 0) -> np.ndarray:
        """Mode shapes or their x-derivatives at deck points, shape (n_points, n_modes).

        Evaluated with the BFS element's own bicubic shape functions (16 non-zeros per point). The
        curvature (``dx_order=2``) is discontinuous across element boundaries ``x = i·L/nx``; there
        the mean of the two one-sided limits is returned.
        """
        return _interpolation(self.spec, x, y, int(dx_order), 0) @ self._phi_full

    def shapes_and_slopes(self, x, y, out=None) -> tuple[np.ndarray, np.ndarray]:
        """Mode shapes and x-slopes at deck points, each (n_points, n_modes), line by line.

        Wheels run at a fixed ``y``, so for each distinct ``y`` the bicubic field reduces to a 1-D
        Hermite interpolant along x: its coefficients ``Σ_b Y_b(y) C[:, b, :]`` are formed once
        and every point then costs 4 terms per mode instead of 16 (the same sums, regrouped, so
        the values agree with :meth:`shapes` to round-off). Many distinct ``y`` (a scattered
        point set): :meth:`shapes` itself. ``out``: see :meth:`~core.bridge.base.ModalModel.shapes_and_slopes`.
        """
        x, y = _points(x, y)
        lines = y[:1] if y.size and np.all(y == y[0]) else np.unique(y)
        if lines.size > 16:
            return super().shapes_and_slopes(x, y, out)
        spec = self.spec
        hermite.check_on_grid(x, spec.length_m)  # points off the deck are refused, as shapes() does
        hermite.check_on_grid(lines, spec.width_m)
        n_m = self.frequencies_hz.size
        phi, slope = (np.empty((x.size, n_m)), np.empty((x.size, n_m))) if out is None else out
        w = np.empty(self.coefficients.shape[2])
        for y0 in lines:
            rows = np.flatnonzero(y == y0) if lines.size > 1 else slice(None)
            e = hermite.point_weights(min(max(float(y0), 0.0), spec.width_m), spec.width_m, spec.ny, w)
            # (n_x_dofs, n_modes): the field along this line, per x DOF (its 4 y-DOFs there)
            cols = slice(2 * e, 2 * e + 4)
            along = np.ascontiguousarray(np.einsum("b,jab->aj", w[cols], self.coefficients[:, :, cols]))
            xr = np.ascontiguousarray(x[rows])
            if lines.size == 1:
                hermite.line_values_and_slopes(along, spec.length_m, spec.nx, xr, phi, slope)
                continue
            values, slopes = np.empty((xr.size, n_m)), np.empty((xr.size, n_m))
            hermite.line_values_and_slopes(along, spec.length_m, spec.nx, xr, values, slopes)
            phi[rows], slope[rows] = values, slopes
        return phi, slope

    # -- influence fields (the plate knows its stiffness) ----------------------------------------
    has_static_stiffness = True

    def _static_rhs(self, xs: float, ys: float, response: str, strain_formula: str) -> np.ndarray:
        """The load vector whose static solution is the influence field (free DOFs)."""
        fe = self.fe
        if response == "deflection":
            return fe.point_load_vector(xs, ys)
        c = self.bottom_fibre()
        if strain_formula == "exact":
            row = fe.interpolation_matrix(xs, ys, dx_order=2)
            return -c * row.toarray()[0]
        s = self.default_strain_spacing_m
        lo = min(max(xs - s, 0.0), self.length_m)
        hi = min(max(xs + s, 0.0), self.length_m)
        rows = fe.interpolation_matrix(np.array([lo, xs, hi]), np.full(3, ys)).toarray()
        return (-c / s**2) * (rows[0] - 2.0 * rows[1] + rows[2])

    def static_influence_field(self, xs: float, ys: float, response: str, strain_formula: str) -> "PlateField":
        """Static influence field of a station by Maxwell–Betti: one FE solve (see :mod:`core.influence`).

        The field keeps the free-DOF solution as ``dofs_free`` (the static influence vector ``u_S``).
        """
        t0 = time.perf_counter()
        fe = self.fe
        u = np.asarray(fe.solve_static(self._static_rhs(xs, ys, response, strain_formula)), dtype=float)
        field = self._field_from_free(u)
        log.debug("static %s influence field at (%g, %g) m: one solve on %d DOFs in %.2f ms",
                  response, xs, ys, fe.n_free, 1e3 * (time.perf_counter() - t0))
        return field

    def _field_from_free(self, u: np.ndarray) -> "PlateField":
        """The field of free-DOF values ``u`` (zeros at the constrained DOFs); needs no FE assembly."""
        spec = self.spec
        n_x, n_y = hermite.n_dofs(spec.nx), hermite.n_dofs(spec.ny)
        full = np.zeros(n_x * n_y)
        full[_free_dofs(spec)[2]] = u
        return PlateField(spec.length_m, spec.width_m, spec.nx, spec.ny, full.reshape(n_x, n_y), dofs_free=u)

    def static_field_to_arrays(self, field: "PlateField") -> dict[str, np.ndarray]:
        """A static influence field as arrays for the disk cache (:mod:`core.bridge.cache`): its free-DOF solution."""
        return {"dofs_free": np.asarray(field.dofs_free, dtype=float)}

    def static_field_from_arrays(self, arrays: Mapping[str, np.ndarray]) -> "PlateField":
        """The field of :meth:`static_field_to_arrays` output, without a solve.

        Raises
        ------
        ValueError
            If the arrays do not fit this model's mesh or are not finite.
        """
        if "dofs_free" not in arrays:
            raise ValueError("static field arrays lack 'dofs_free'")
        u = np.array(arrays["dofs_free"], dtype=float)
        n_free = _free_dofs(self.spec)[2].size
        if u.shape != (n_free,):
            raise ValueError(f"dofs_free: expected shape ({n_free},) for this mesh, got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise ValueError("dofs_free: not finite")
        return self._field_from_free(u)

    def modal_influence_field(self, weights: np.ndarray) -> "PlateField":
        """``Σ_j w_j φ_j`` as one bicubic field (the weighted sum of the mode coefficients)."""
        spec = self.spec
        coef = np.tensordot(weights, self.coefficients, axes=1)
        return PlateField(spec.length_m, spec.width_m, spec.nx, spec.ny, coef)

    def nodal_deflections(self) -> np.ndarray:
        """Mode deflections at the mesh nodes, shape (n_modes, nx+1, ny+1) (m)."""
        return self.coefficients[:, ::2, ::2].copy()

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The eigen-solution as plain arrays (for an NPZ cache); see :meth:`from_arrays`."""
        return {
            "frequencies_hz": self.frequencies_hz.copy(),
            "coefficients": self.coefficients.copy(),
        }

    @classmethod
    def from_arrays(cls, spec: PlateSpec, arrays: Mapping[str, np.ndarray]) -> "PlateModel":
        """Rebuild a model from :meth:`to_arrays` output without re-solving.

        Raises
        ------
        ValueError
            If the arrays do not fit ``spec`` (mode count or mesh).
        """
        missing = {"frequencies_hz", "coefficients"} - set(arrays)
        if missing:
            raise ValueError(f"plate arrays lack {sorted(missing)}")
        freqs = np.asarray(arrays["frequencies_hz"], dtype=float)
        if freqs.shape != (spec.n_modes,):
            raise ValueError(f"frequencies_hz: expected {spec.n_modes} modes for this spec, got shape {freqs.shape}")
        return cls(spec, freqs, np.asarray(arrays["coefficients"], dtype=float))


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
        The same field on the free DOFs (kept for :func:`core.responses.inertia_response_fe`).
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
        """The field averaged exactly over a ``length_m × width_m`` patch centred on each point (:mod:`core.contact`)."""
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


def _hermite_rows(u: np.ndarray, length: float, n_el: int, n_dofs: int) -> np.ndarray:
    """Dense (n_points, n_dofs) matrix of the 1-D Hermite basis at points in [0, length]."""
    dofs, vals = hermite.basis(np.clip(u, 0.0, length), length, n_el)
    rows = np.zeros((u.size, n_dofs))
    np.add.at(rows, (np.repeat(np.arange(u.size), 4), dofs.ravel()), vals.ravel())
    return rows
