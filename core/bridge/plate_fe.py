"""The plate's finite-element matrices: free DOFs of the supports, the Kronecker-product assembly
of the Bogner–Fox–Schmit mesh, interpolation matrices at points, and the eigen-solve
(:class:`PlateFE`). The element and boundary conditions are described in :mod:`core.bridge.plate`.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from . import hermite
from .restraint import kept_dofs, restraint_of, zone_matrices

if TYPE_CHECKING:  # for annotations; the functions import it, few runs need it
    import scipy.sparse as sp


# Free-DOF count up to which the eigenproblem is solved densely (LAPACK) instead of with ARPACK;
# measured break-even for 20 modes is ~300 DOFs (a 12×8 mesh).
_DENSE_MAX_DOFS = 300


def _free_dofs(spec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Kept 1-D DOFs along x and y, and the full-DOF index of each free 2-D DOF (the FE order)."""
    free_x = _free_x(spec)
    free_y = _free_1d(spec.ny, spec.supports == "ss-all")
    return free_x, free_y, (free_x[:, None] * hermite.n_dofs(spec.ny) + free_y[None, :]).ravel()


def _free_x(spec) -> np.ndarray:
    """Kept 1-D DOFs along x: a rigid bearing at ``x = 0, L`` removes the end's value DOF (a simple
    support), a clamped edge (infinite rotational stiffness) its slope DOF too."""
    r = restraint_of(spec, spec.length_m)
    if r.is_plain:
        return _free_1d(spec.nx, True)
    return kept_dofs(spec.nx, *(math.isinf(k) for k in r.bearing + r.rotational))


def _free_1d(n_el: int, supported_ends: bool) -> np.ndarray:
    """Kept 1-D DOF indices: a simple support at both ends removes the end nodes' value DOFs."""
    n = hermite.n_dofs(n_el)
    keep = np.ones(n, dtype=bool)
    if supported_ends:
        keep[0] = False
        keep[n - 2] = False
    return np.flatnonzero(keep)


def _points(x, y) -> tuple[np.ndarray, np.ndarray]:
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    return np.ravel(x), np.ravel(y)


def _interpolation(spec, x, y, dx_order: int, dy_order: int) -> sp.csr_matrix:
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

    def __init__(self, spec):
        import scipy.sparse as sp  # lazily: a run on cached modes never needs it
        self.spec = spec
        self.n_x_dofs = hermite.n_dofs(spec.nx)
        self.n_y_dofs = hermite.n_dofs(spec.ny)
        self.n_full = self.n_x_dofs * self.n_y_dofs
        free_x, free_y, self.free = _free_dofs(spec)
        self.n_free = self.free.size

        hx = hermite.matrices(spec.length_m, spec.nx)
        hy = hermite.matrices(spec.width_m, spec.ny)
        restraint = restraint_of(spec, spec.length_m)
        # A softened zone: D varies with x only, so the stiffness keeps its Kronecker form with the
        # x-factors weighted by D(x)/D (exactly; the mass factor Mx stays unweighted).
        kx = hx
        if restraint.zone is not None:
            zone = zone_matrices(spec.length_m, spec.nx, restraint.zone)
            kx = [sp.csr_matrix(m + (restraint.zone.factor - 1.0) * z) for m, z in zip(hx, zone)]
        # The kept DOFs are a Cartesian product, so reducing the 1-D factors then taking Kronecker
        # products gives exactly the reduced 2-D matrices, in the order of ``self.free``.
        rx = [m[free_x][:, free_x] for m in kx]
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
        # Edge springs along x = 0 and x = L, per metre of edge: ½ ∫ k (∂w/∂x)² dy on the slope DOFs
        # and ½ ∫ k_v w² dy on the value DOFs, i.e. the spring diagonal along x ⊗ ∫ Y Y dy.
        springs = restraint.end_springs(self.n_x_dofs)[free_x]
        if springs.any():
            self.K = (self.K + sp.kron(sp.diags(springs), my)).tocsc()
        mx = hx.mass[free_x][:, free_x] if kx is not hx else mx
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


def _hermite_rows(u: np.ndarray, length: float, n_el: int, n_dofs: int) -> np.ndarray:
    """Dense (n_points, n_dofs) matrix of the 1-D Hermite basis at points in [0, length]."""
    dofs, vals = hermite.basis(np.clip(u, 0.0, length), length, n_el)
    rows = np.zeros((u.size, n_dofs))
    np.add.at(rows, (np.repeat(np.arange(u.size), 4), dofs.ravel()), vals.ravel())
    return rows
