"""Supports that are neither pinned nor rigid, and a stiffness that varies along the span.

Shared by the finite-element beam (:mod:`core.bridge.fe_beam`) and the plate
(:mod:`core.bridge.plate_fe`); both are meshed along x with the cubic Hermite elements of
:mod:`core.bridge.hermite`, so the options act on the same 1-D DOFs (value ``2i``, slope ``2i + 1``
at node ``i``):

* **rotational restraint** ``support_rotational_stiffness`` at the supported ends ``x = 0`` and
  ``x = L``: a spring ``k_r`` on the slope DOF of the end node, end moment ``M = k_r · θ``
  (N·m/rad for a beam, N·m/rad per metre of edge for a plate). ``0`` is pinned, ``math.inf``
  clamped (the slope DOF is removed), anything between is a partly fixed end;
* **bearing stiffness** ``bearing_stiffness``: a vertical spring ``k_v`` on the value DOF of the end
  node (N/m for a beam, N/m per metre of edge for a plate). ``None`` or ``math.inf`` is a rigid
  bearing (the value DOF is removed, as before); a finite value keeps the DOF free;
* a **softened zone** (:class:`SoftenedZone`): EI (or the plate's D) times ``factor`` for
  ``start_m ≤ x ≤ end_m``. The stiffness matrices become integrals weighted by ``s(x) = 1 +
  (factor − 1) · [start ≤ x ≤ end]``, computed as the unweighted ones plus ``factor − 1`` times
  the integrals over the zone (:func:`zone_matrices`, exact: Gauss–Legendre on the part of each
  element inside the zone). The mass is not changed.

Each of the first two is one number for both ends or a pair ``(start, end)``. A spec's fields for
these options are made with :func:`option_field`: at their defaults they stay out of the spec's
cache key, so a spec that does not use them keys exactly as before (:mod:`core.bridge.cache`).
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Mapping

import numpy as np

from . import hermite
from .cache import OMIT_AT_DEFAULT

__all__ = ["Restraint", "SoftenedZone", "kept_dofs", "normalise_options", "option_field", "restraint_of", "zone_matrices"]

# 4-point Gauss–Legendre on [0, 1]: exact for the degree-6 products of two cubics (∫N N).
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(4)
_GAUSS_X, _GAUSS_W = 0.5 * (_GAUSS_X + 1.0), 0.5 * _GAUSS_W


def option_field(default):
    """A dataclass field for a support option: left out of the cache key while at ``default``."""
    return dataclasses.field(default=default, metadata={OMIT_AT_DEFAULT: True})


@dataclasses.dataclass(frozen=True)
class SoftenedZone:
    """A part of the span whose bending stiffness is ``factor`` times the rest's.

    Parameters
    ----------
    start_m, end_m : float
        The zone ``start_m ≤ x ≤ end_m`` (m), ``0 ≤ start_m < end_m ≤ L``.
    factor : float
        EI (or D) inside the zone over EI outside, > 0 (< 1 softens, e.g. a cracked part; > 1 stiffens).
    """

    start_m: float
    end_m: float
    factor: float

    def __post_init__(self):
        for name in ("start_m", "end_m", "factor"):
            if not math.isfinite(_real(f"softened_zone.{name}", getattr(self, name))):
                raise ValueError(f"softened_zone.{name}: must be finite, got {getattr(self, name)!r}")
        if not 0.0 <= self.start_m < self.end_m:
            raise ValueError(f"softened_zone: needs 0 <= start_m < end_m, got {self.start_m!r}, {self.end_m!r}")
        if not self.factor > 0.0:
            raise ValueError(f"softened_zone.factor: must be positive, got {self.factor!r}")

    def weight(self, x) -> np.ndarray:
        """The stiffness factor ``s(x)`` at points (1 outside the zone)."""
        x = np.asarray(x, dtype=float)
        return np.where((x >= self.start_m) & (x <= self.end_m), float(self.factor), 1.0)


def _real(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or math.isnan(value):
        raise ValueError(f"{name}: must be a number, got {value!r}")
    return float(value)


def _pair(name: str, value, rigid_if_none: bool) -> tuple[float, float]:
    """``(start, end)`` of one number or a pair; None → inf where allowed; each ≥ 0 (> 0 for a bearing)."""
    values = tuple(value) if isinstance(value, (tuple, list)) else (value, value)
    if len(values) != 2:
        raise ValueError(f"{name}: one number or a pair (start, end), got {value!r}")
    out = []
    for v in values:
        if v is None and rigid_if_none:
            out.append(math.inf)
            continue
        v = _real(name, v)
        if rigid_if_none and not v > 0.0:
            raise ValueError(f"{name}: a bearing stiffness must be positive (None or inf: rigid), got {value!r}")
        if not v >= 0.0:
            raise ValueError(f"{name}: must be >= 0 (0 pinned, inf clamped), got {value!r}")
        out.append(v)
    return out[0], out[1]


@dataclasses.dataclass(frozen=True)
class Restraint:
    """The support options of a spec, checked and in one form: a pair per end, inf for rigid.

    Attributes
    ----------
    rotational : (float, float)
        ``k_r`` at ``x = 0`` and ``x = L`` (N·m/rad, per metre of edge on a plate); 0 pinned, inf clamped.
    bearing : (float, float)
        ``k_v`` at both ends (N/m, per metre of edge on a plate); inf rigid.
    zone : SoftenedZone or None
    """

    rotational: tuple[float, float] = (0.0, 0.0)
    bearing: tuple[float, float] = (math.inf, math.inf)
    zone: SoftenedZone | None = None

    @property
    def is_plain(self) -> bool:
        """Pinned, rigid bearings and a uniform stiffness: the options change nothing."""
        return self.rotational == (0.0, 0.0) and self.bearing == (math.inf, math.inf) and self.zone is None

    def end_springs(self, n_dofs: int) -> np.ndarray:
        """The springs' diagonal on the 1-D DOFs along x (finite values only; rigid ones are removed DOFs)."""
        d = np.zeros(n_dofs)
        for dof, k in ((0, self.bearing[0]), (1, self.rotational[0]),
                       (n_dofs - 2, self.bearing[1]), (n_dofs - 1, self.rotational[1])):
            if math.isfinite(k):
                d[dof] = k
        return d


def restraint_of(spec, length_m: float) -> Restraint:
    """The :class:`Restraint` of a spec's ``support_rotational_stiffness``, ``bearing_stiffness`` and
    ``softened_zone`` (a :class:`SoftenedZone` or a mapping ``{start_m, end_m, factor}``); raises
    ValueError naming the field."""
    zone = spec.softened_zone
    if isinstance(zone, Mapping):
        zone = _zone_of(zone)
    if zone is not None:
        if not isinstance(zone, SoftenedZone):
            raise ValueError(f"softened_zone: a SoftenedZone or {{start_m, end_m, factor}}, got {zone!r}")
        if zone.end_m > length_m * (1.0 + 1e-12):
            raise ValueError(f"softened_zone.end_m: must not exceed the span {length_m} m, got {zone.end_m!r}")
    return Restraint(rotational=_pair("support_rotational_stiffness", spec.support_rotational_stiffness, False),
                     bearing=_pair("bearing_stiffness", spec.bearing_stiffness, True), zone=zone)


def normalise_options(spec) -> None:
    """In a frozen spec's ``__post_init__``: a pair as a tuple, or as one number when both ends are
    alike; a rigid bearing (inf) as None; a mapping zone as a :class:`SoftenedZone` (so the spec stays
    hashable, and equal supports spelled differently give equal specs and one cache key)."""
    def rigid_as_none(v):
        return None if isinstance(v, numbers.Real) and not isinstance(v, bool) and v == math.inf else v

    for name in ("support_rotational_stiffness", "bearing_stiffness"):
        value = getattr(spec, name)
        if isinstance(value, (list, tuple)):
            value = tuple(rigid_as_none(v) if name == "bearing_stiffness" else v for v in value)
            if len(value) == 2 and value[0] == value[1] and not isinstance(value[0], bool):
                value = value[0]
        object.__setattr__(spec, name, rigid_as_none(value) if name == "bearing_stiffness" else value)
    if isinstance(spec.softened_zone, Mapping):
        object.__setattr__(spec, "softened_zone", _zone_of(spec.softened_zone))


def _zone_of(mapping: Mapping) -> SoftenedZone:
    try:
        return SoftenedZone(**mapping)
    except TypeError:
        raise ValueError(f"softened_zone: needs exactly start_m, end_m and factor, got {sorted(mapping)}") from None


def kept_dofs(n_el: int, rigid_start: bool, rigid_end: bool, clamped_start: bool = False,
              clamped_end: bool = False) -> np.ndarray:
    """Kept 1-D DOF indices: a rigid bearing removes the end node's value DOF, a clamp its slope DOF."""
    n = hermite.n_dofs(n_el)
    keep = np.ones(n, dtype=bool)
    keep[0], keep[n - 2] = not rigid_start, not rigid_end
    keep[1], keep[n - 1] = not clamped_start, not clamped_end
    return np.flatnonzero(keep)


def zone_matrices(length: float, n_el: int, zone: SoftenedZone) -> hermite.HermiteMatrices:
    """The four 1-D matrices of :func:`core.bridge.hermite.matrices` integrated over the zone only.

    Dense arrays ``(n_dofs, n_dofs)``: ``∫_zone N_i N_j``, ``∫_zone N_i' N_j'``, ``∫_zone N_i'' N_j''``
    and ``∫_zone N_i'' N_j`` (row index carries the second derivative), by 4-point Gauss–Legendre
    on the part of every element that lies in the zone (exact for these polynomials).
    """
    le = float(length) / int(n_el)
    n = hermite.n_dofs(n_el)
    out = [np.zeros((n, n)) for _ in range(4)]
    lo, hi = float(zone.start_m), min(float(zone.end_m), float(length))
    first, last = int(math.floor(lo / le)), min(int(math.ceil(hi / le)), int(n_el))
    for e in range(max(first, 0), last):
        a, b = max(lo, e * le), min(hi, (e + 1) * le)
        if b <= a:
            continue
        xi = (a + (b - a) * _GAUSS_X - e * le) / le  # local coordinates of the Gauss points
        w = (b - a) * _GAUSS_W
        n0, n1, n2 = (hermite.shape_functions(xi, le, order) for order in (0, 1, 2))
        block = slice(2 * e, 2 * e + 4)
        for m, (p, q) in zip(out, ((n0, n0), (n1, n1), (n2, n2), (n2, n0))):
            m[block, block] += np.einsum("g,gi,gj->ij", w, p, q)
    return hermite.HermiteMatrices(*out)
