"""An Euler–Bernoulli beam whose supports are springs, or whose stiffness varies: cubic Hermite elements.

A :class:`~core.bridge.beam.BeamSpec` with ``support_rotational_stiffness``, ``bearing_stiffness`` or
``softened_zone`` (see :mod:`core.bridge.restraint`) builds this model; without them it keeps its
closed-form sine modes. The closed form no longer applies with end springs, so the beam is meshed
with ``n_el`` cubic Hermite elements (:mod:`core.bridge.beam_mesh`: DOFs ``w`` and ``∂w/∂x`` at every
node; equal elements but for the nodes nearest the zone's edges, moved onto them, so that every
element has one EI):

``K = Σ_e EI_e ∫N''N'' + diag(springs)``,  ``M = μ Σ_e ∫N N``

with the springs on the end nodes' DOFs (a rotational spring on the slope, a bearing on the value)
and rigid supports removed DOFs. The modes are the lowest eigenpairs of ``K φ = ω² M φ`` (dense
LAPACK up to 400 DOFs, else shift-invert Lanczos), mass-normalised (``∫ μ φ² dx = 1``) and signed so
that the first nodal deflection from ``x = 0`` that is not negligible is positive (``sin(jπx/L)`` in
the pinned limit).

Accuracy
--------
* Frequencies: the cubic element's eigenvalue error is of order ``(h/λ)⁴`` for a mode of half
  wavelength ``λ``; :func:`n_elements` takes at least 6 elements per half wave of the highest mode
  kept (its error ≈ 5e-5) and never fewer than 96 (the first three modes then agree with the exact
  ones to ≈ 1e-7; more elements would not help them: K's round-off grows as ``n_el⁴``).
* Mode-shape curvature (strain) is the cubic's, piecewise linear: ≈ 1e-4 relative on the first
  mode, growing as the square of the mode number (≈ 1 % on the tenth of 96 elements).
* Static influence lines are exact (to round-off, ≈ 1e-15): they are solved on a mesh of their own,
  with nodes only at the ends and where EI changes (:class:`~core.bridge.beam_mesh.BeamStaticLine`).
"""
from __future__ import annotations

import numpy as np

from .base import ModalModel
from .beam_mesh import BeamMesh, BeamStaticLine, modal_nodes, static_nodes
from .restraint import restraint_of

__all__ = ["FEBeamModel", "PARTLY_FIXED_20M", "n_elements", "rotational_stiffness_for_moment_reduction"]

#: Fewest elements, and elements per mode kept.
_MIN_ELEMENTS, _ELEMENTS_PER_MODE = 96, 6


def n_elements(n_modes: int) -> int:
    """Elements of an FE beam's modes: even (mid-span is a node), ≥ 96 and ≥ 6 per mode kept."""
    n = max(_MIN_ELEMENTS, _ELEMENTS_PER_MODE * int(n_modes))
    return n + n % 2


def rotational_stiffness_for_moment_reduction(reduction: float, flexural_rigidity_nm2: float,
                                              length_m: float) -> float:
    """Equal end springs ``k_r`` (N·m/rad) that take ``reduction`` off the mid-span moment of a central load.

    A central load ``P`` on a beam with end springs ``k`` (pinned vertically, uniform EI): the
    simply supported end rotation ``PL²/(16 EI)`` less that of the two end moments ``M`` (hogging),
    ``M L/(2 EI)``, is the rotation the springs see, ``θ = M / k``. So ``M = (PL/8) · κ/(2 + κ)``
    with ``κ = kL/EI`` (``PL/8`` clamped), the mid-span moment is ``PL/4 − M``, and a reduction
    ``r = M/(PL/4) = κ / (2 (2 + κ))`` needs ``κ = 4r / (1 − 2r)``, ``0 ≤ r < ½``
    (20 %: ``κ = 4/3``).
    """
    r = float(reduction)
    if not 0.0 <= r < 0.5:
        raise ValueError(f"reduction: end springs take between 0 and 50 % off the mid-span moment, got {r!r}")
    return 4.0 * r / (1.0 - 2.0 * r) * float(flexural_rigidity_nm2) / float(length_m)


#: Issue 21's partly fixed beam: a 20 m concrete deck beam, μ = 10 t/m and EI = 1.33e10 N·m²
#: (E = 35 GPa, I = 0.38 m⁴), end springs taking 20 % off the mid-span moment of a central load:
#: k_r = 4EI/(3L) = 8.867e8 N·m/rad (κ = 4/3). Its first frequency is 5.51 Hz (λ₁ = β₁L = 3.4647),
#: the nominal pinned beam's 4.53 Hz; its static mid-span deflection under a central load is 0.70
#: of the pinned one's, ``PL³/(48 EI) · (1 − 3κ/(4 (2 + κ)))`` (tests/core/test_end_restraint.py).
PARTLY_FIXED_20M = {"length_m": 20.0, "flexural_rigidity_nm2": 1.33e10, "mass_per_length_kg_m": 1.0e4,
                    "support_rotational_stiffness": 4.0 / 3.0 * 1.33e10 / 20.0}


class FEBeamModel(ModalModel):
    """Modes and static stiffness of a :class:`~core.bridge.beam.BeamSpec` with support options.

    Attributes
    ----------
    n_el : int
        Elements along the span for the modes (:func:`n_elements`).
    restraint : Restraint
        The spec's options, checked.
    mesh : BeamMesh
        The FE system of the modes (``mesh.K``, ``mesh.M``, ``mesh.nodes``).
    coefficients : ndarray, shape (n_dofs, n_modes)
        Mass-normalised mode coefficients on all DOFs of ``mesh`` (removed ones zero).
    """

    has_static_stiffness = True

    def __init__(self, spec):
        self.spec = spec
        self.length_m = float(spec.length_m)
        self.width_m = 0.0
        self.bottom_fibre_m = spec.bottom_fibre_m
        self.restraint = r = restraint_of(spec, self.length_m)
        self.n_el = n_elements(spec.n_modes)
        self.mesh = BeamMesh(spec, r, modal_nodes(self.length_m, self.n_el, r))
        if spec.n_modes >= self.mesh.free.size - 1:
            raise ValueError(f"n_modes: at most {self.mesh.free.size - 2} modes on this beam's {self.n_el} elements")
        omega2, coef = self.mesh.eigen(int(spec.n_modes))
        self.frequencies_hz = np.sqrt(omega2) / (2.0 * np.pi)
        self.damping_ratios = np.full(omega2.size, float(spec.damping_ratio))
        self.coefficients = coef
        self.coefficients.flags.writeable = False
        self._statics = None

    def shapes(self, x, y=None, dx_order: int = 0) -> np.ndarray:
        """Mode shapes (m per unit modal coordinate) or their x-derivatives at points on the deck; a
        curvature at a node is the mean of the two elements' values."""
        if dx_order not in (0, 1, 2):
            raise ValueError(f"dx_order must be 0, 1 or 2, got {dx_order}")
        return self.mesh.values(self.coefficients, np.ravel(x), dx_order)

    def shapes_and_slopes(self, x, y=None, out=None) -> tuple[np.ndarray, np.ndarray]:
        """Shapes and slopes together (one element search per point)."""
        el, xi = self.mesh.locate(np.ravel(x))
        pair = []
        for order in (0, 1):
            dofs, vals = self.mesh.basis(el, xi, order)
            pair.append(np.einsum("pk,pkj->pj", vals, self.coefficients[dofs]))
        if out is None:
            return pair[0], pair[1]
        out[0][...], out[1][...] = pair
        return out

    def static_influence_field(self, xs: float, ys: float, response: str, strain_formula: str) -> BeamStaticLine:
        """Exact influence line of the station at ``xs`` (``ys`` ignored), on the static mesh."""
        if self._statics is None:
            self._statics = BeamMesh(self.spec, self.restraint, static_nodes(self.length_m, self.restraint))
        three = self.default_strain_spacing_m if (response == "strain" and strain_formula == "three_node") else None
        c = self.bottom_fibre() if response == "strain" else None
        return BeamStaticLine(self._statics, xs, response, c, three)
