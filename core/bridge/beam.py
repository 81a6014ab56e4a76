"""Simply supported Euler–Bernoulli beam with closed-form modes.

Mode j: ``φ_j(x) = √(2/(μL)) · sin(jπx/L)`` (mass-normalised: ``∫ μ φ_j² dx = 1``) and
``ω_j = (jπ/L)² √(EI/μ)``. The beam ignores ``y``.

With end springs or a softened zone (:mod:`core.bridge.restraint`) the sines no longer apply and
the spec builds the finite-element beam of :mod:`core.bridge.fe_beam` instead.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .deck import on_deck
from .base import ModalModel
from .restraint import SoftenedZone, normalise_options, option_field, restraint_of


@dataclass(frozen=True)
class BeamSpec:
    """A beam: simply supported, or with end springs and a softened zone.

    Parameters
    ----------
    length_m : float
        Span (m).
    flexural_rigidity_nm2 : float
        EI (N·m²).
    mass_per_length_kg_m : float
        μ (kg/m).
    damping_ratio : float
        Modal damping ratio, the same for every mode.
    n_modes : int
        Number of modes kept.
    bottom_fibre_m : float or None
        Neutral axis to bottom fibre (m); needed only for strain.
    support_rotational_stiffness : float or (float, float)
        End rotational springs ``k_r`` (N·m/rad), end moment ``M = k_r θ``: one value for both
        ends or ``(at x = 0, at x = L)``; 0 pinned (default), ``math.inf`` clamped. The partly
        fixed beam of issue 21 ("springs that take 20 % off the mid-span moment of a central
        load") has ``k_r = 4 EI / (3 L)`` (:func:`core.bridge.fe_beam.rotational_stiffness_for_moment_reduction`,
        the example :data:`core.bridge.fe_beam.PARTLY_FIXED_20M`).
    bearing_stiffness : float, (float, float) or None
        Vertical bearing springs ``k_v`` (N/m) at the ends; None (default) or ``math.inf`` rigid.
    softened_zone : SoftenedZone, mapping or None
        EI times ``factor`` for ``start_m ≤ x ≤ end_m`` (m).

    Without the last three (their defaults) the beam has its closed-form modes (:class:`BeamModel`);
    with any of them it is the finite-element beam of :mod:`core.bridge.fe_beam`.
    """

    length_m: float
    flexural_rigidity_nm2: float
    mass_per_length_kg_m: float
    damping_ratio: float = 0.0
    n_modes: int = 10
    bottom_fibre_m: float | None = None
    support_rotational_stiffness: float | tuple[float, float] = option_field(0.0)
    bearing_stiffness: float | tuple[float, float] | None = option_field(None)
    softened_zone: SoftenedZone | None = option_field(None)

    def __post_init__(self):
        normalise_options(self)
        restraint_of(self, float(self.length_m))  # raises ValueError naming a bad option

    @property
    def closed_form(self) -> bool:
        """Whether the beam is simply supported with a uniform EI (sine modes)."""
        return restraint_of(self, float(self.length_m)).is_plain

    def build(self) -> ModalModel:
        if self.closed_form:
            return BeamModel(self)
        from .fe_beam import FEBeamModel  # only a restrained beam needs the FE machinery

        return FEBeamModel(self)


class BeamModel(ModalModel):
    """Closed-form modes of a :class:`BeamSpec`."""

    def __init__(self, spec: BeamSpec):
        self.spec = spec
        self.length_m = float(spec.length_m)
        self.width_m = 0.0
        self.bottom_fibre_m = spec.bottom_fibre_m
        j = np.arange(1, spec.n_modes + 1, dtype=float)
        self._wavenumbers = j * np.pi / self.length_m
        omega = self._wavenumbers**2 * np.sqrt(spec.flexural_rigidity_nm2 / spec.mass_per_length_kg_m)
        self.frequencies_hz = omega / (2.0 * np.pi)
        self.damping_ratios = np.full(spec.n_modes, float(spec.damping_ratio))
        self._amplitude = np.sqrt(2.0 / (spec.mass_per_length_kg_m * self.length_m))

    def shapes_and_slopes(self, x, y=None, out=None) -> tuple[np.ndarray, np.ndarray]:
        """Mode shapes and slopes together: one sine and cosine per point (a rotation gives the
        higher harmonics), which agrees with :meth:`shapes` to ≈ j·1e-16 relative. ``out``: see
        :meth:`~core.bridge.base.ModalModel.shapes_and_slopes`."""
        from ._kernels import sine_series  # compiled; only the solver's tabulation needs it

        x = np.atleast_1d(np.asarray(x, dtype=float))
        n = self._wavenumbers.size
        s, c = (np.empty((x.size, n)), np.empty((x.size, n))) if out is None else out
        sine_series(x * (np.pi / self.length_m), n, s, c)
        s *= self._amplitude
        c *= self._amplitude * self._wavenumbers
        return s, c

    def shapes(self, x, y=None, dx_order: int = 0) -> np.ndarray:
        x = np.atleast_1d(np.asarray(x, dtype=float))
        arg = np.multiply.outer(x, self._wavenumbers)
        k = self._wavenumbers
        if dx_order == 0:
            out = np.sin(arg)
        elif dx_order == 1:
            out = np.cos(arg) * k
        elif dx_order == 2:
            out = -np.sin(arg) * k**2
        else:
            raise ValueError(f"dx_order must be 0, 1 or 2, got {dx_order}")
        return self._amplitude * out

    # The closed-form beam knows its stiffness: textbook influence lines.
    has_static_stiffness = True

    def static_influence_field(self, xs: float, ys: float, response: str, strain_formula: str) -> "BeamStaticField":
        """Influence line of a simply supported beam at ``xs`` (``ys`` is ignored)."""
        three = self.default_strain_spacing_m if (response == "strain" and strain_formula == "three_node") else None
        c = self.bottom_fibre() if response == "strain" else None
        return BeamStaticField(self.length_m, self.spec.flexural_rigidity_nm2, xs, response, c, three)


class BeamStaticField:
    """Closed-form influence line of a simply supported Euler–Bernoulli beam.

    Parameters
    ----------
    length : float
        Span ``L`` (m).
    ei : float
        Flexural rigidity (N·m²).
    xs : float
        Station position (m).
    response : {"deflection", "strain"}
    bottom_fibre : float or None
        Neutral axis to bottom fibre ``c`` (m); required for strain.
    three_node_spacing : float or None
        When given (strain only), use ``−c (δ(x_S − s) − 2 δ(x_S) + δ(x_S + s)) / s²``.
    """

    def __init__(self, length: float, ei: float, xs: float, response: str, bottom_fibre: float | None,
                 three_node_spacing: float | None):
        self.length, self.ei, self.xs = float(length), float(ei), float(xs)
        self.response = response
        self.c = None if bottom_fibre is None else float(bottom_fibre)
        self.s = None if three_node_spacing is None else float(three_node_spacing)

    def deflection(self, xs, a: np.ndarray) -> np.ndarray:
        """Deflection at ``xs`` under a unit load at ``a`` (m/N), symmetric in ``xs`` and ``a``."""
        L = self.length
        x1 = np.minimum(xs, a)
        x2 = np.maximum(xs, a)
        return x1 * (L - x2) * (2.0 * L * x2 - x1 * x1 - x2 * x2) / (6.0 * self.ei * L)

    def moment(self, a: np.ndarray) -> np.ndarray:
        """Bending moment at the station under a unit load at ``a`` (N·m/N), sagging positive."""
        x1 = np.minimum(self.xs, a)
        x2 = np.maximum(self.xs, a)
        return x1 * (self.length - x2) / self.length

    def __call__(self, x: np.ndarray, y: np.ndarray | None = None) -> np.ndarray:
        inside = on_deck(x, None, self.length, 0.0)
        a = np.clip(x, 0.0, self.length)
        if self.response == "deflection":
            vals = self.deflection(self.xs, a)
        elif self.s is None:
            vals = self.c * self.moment(a) / self.ei
        else:
            s = self.s
            lo = min(max(self.xs - s, 0.0), self.length)
            hi = min(max(self.xs + s, 0.0), self.length)
            second = (self.deflection(lo, a) - 2.0 * self.deflection(self.xs, a) + self.deflection(hi, a)) / s**2
            vals = -self.c * second
        return np.where(inside, vals, 0.0)
