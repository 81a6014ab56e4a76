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
  ``X_a(x) · Y_b(y)`` of 1-D cubic Hermite functions (:mod:`core.bridge.hermite`), so the global matrices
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

Support options at ``x = 0`` and ``x = L`` (:mod:`core.bridge.restraint`), in either case:

* ``support_rotational_stiffness`` ``k_r`` (N·m/rad per metre of edge): ``½ ∫ k_r (∂w/∂x)² dy``
  along the edge, i.e. ``K += k_r · e_θ e_θᵀ ⊗ My`` with ``e_θ`` the edge node's slope DOF along x
  and ``My = ∫ Y Y dy`` (the 1-D mass-like matrix across the width); ``math.inf`` clamps the edge
  (removes the slope DOF, as a simple support removes the value DOF);
* ``bearing_stiffness`` ``k_v`` (N/m per metre of edge): ``K += k_v · e_w e_wᵀ ⊗ My`` on the edge's
  value DOF, which then stays free instead of being removed; None (default) is rigid;
* ``softened_zone``: D times ``factor`` for ``start_m ≤ x ≤ end_m``. D then depends on x only, so
  ``K`` keeps its Kronecker form with the x-factors ``Mx, Gx, Cx, Bx`` of the stiffness replaced
  by their ``D(x)/D``-weighted integrals (exact; the mass keeps the plain ``Mx``). Put the zone's
  edges on element boundaries (multiples of ``L / nx``): an element cut by an edge is integrated
  exactly but its cubic cannot follow the jump in curvature, and the error is then of order ``h``
  instead of ``h⁴`` (f1 ≈ 1e-3 off at ``nx = 24`` on the 12 m test slab, against 3e-7 with the
  edges on boundaries).

At their defaults the options change nothing (the same matrices, bit for bit, and the same cache key).
"""
from __future__ import annotations

import dataclasses
import logging
import math
import numbers
import time
from typing import Mapping

import numpy as np

from . import hermite
from .base import ModalModel
from .plate_fe import PlateFE, _free_1d, _free_dofs, _free_x, _interpolation, _points
from .plate_field import PlateField
from .restraint import SoftenedZone, normalise_options, option_field, restraint_of

__all__ = ["PlateFE", "PlateField", "PlateModel", "PlateSpec", "SUPPORTS"]

log = logging.getLogger(__name__)

SUPPORTS = ("ss-free", "ss-all")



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
    support_rotational_stiffness : float or (float, float)
        Rotational springs along ``x = 0`` and ``x = L`` (N·m/rad per metre of edge), one value for
        both or ``(at x = 0, at x = L)``; 0 pinned (default), ``math.inf`` clamped.
    bearing_stiffness : float, (float, float) or None
        Vertical bearing springs along those edges (N/m per metre of edge); None (default) rigid.
    softened_zone : SoftenedZone, mapping or None
        D times ``factor`` for ``start_m ≤ x ≤ end_m`` (m).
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
    support_rotational_stiffness: float | tuple[float, float] = option_field(0.0)
    bearing_stiffness: float | tuple[float, float] | None = option_field(None)
    softened_zone: SoftenedZone | None = option_field(None)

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
        normalise_options(self)
        restraint_of(self, float(self.length_m))  # raises ValueError naming a bad option
        n_free = _free_x(self).size * _free_1d(self.ny, self.supports == "ss-all").size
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


# ---------------------------------------------------------------------------------------------
# Point evaluation shared by the FE system and the modal model
# ---------------------------------------------------------------------------------------------


# ---------------------------------------------------------------------------------------------
# FE system
# ---------------------------------------------------------------------------------------------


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
        """Static influence field of a station by Maxwell–Betti: one FE solve (see :mod:`core.responses.influence`).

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


