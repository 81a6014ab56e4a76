"""Influence surfaces of measuring stations.

The **influence surface** of a station ``S`` for a response ``r`` (deflection or bottom-fibre
strain) is the value of ``r`` at ``S`` caused by a unit downward static load placed at a deck point
``A = (x, y)``: ``IS_S(A)`` in m/N (deflection) or 1/N (strain). A slowly moving axle load ``P``
at ``A(t)`` then gives ``r(t) ≈ P · IS_S(A(t))`` (Deng & Cai 2010), and the identification of
axle loads inverts exactly this relation.

Two ways of computing it are offered.

``method="static"``
    From the stiffness of the structure: a capability of each bridge model
    (:meth:`~core.bridge.base.ModalModel.static_influence_field`, offered where
    ``has_static_stiffness``). For the plate FE model, Maxwell–Betti reciprocity needs **one**
    static solve per station: with ``N_A`` the interpolation row of the deflection at ``A`` and
    ``K`` the (symmetric) stiffness,

    * deflection: ``IS_S(A) = N_S K⁻¹ N_Aᵀ = N_A · u`` with ``u = K⁻¹ N_Sᵀ`` — the deflection field
      under a unit load *at the station*;
    * strain (``ε = −c ∂²w/∂x²``): ``IS_S(A) = −c B_S K⁻¹ N_Aᵀ = N_A · u`` with
      ``u = K⁻¹ (−c B_Sᵀ)`` and ``B_S`` the curvature (``∂²/∂x²``) row at ``S``; or, with
      ``strain_formula="three_node"``, the paper's three-deflection approximation
      ``−c (N(x_S − s) − 2 N(x_S) + N(x_S + s)) / s²`` (``s`` the element length) in place of
      ``−c B_S``.

    For the closed-form beam the textbook influence lines of a simply supported Euler–Bernoulli
    beam are used.

``method="modal"``
    The truncated modal flexibility ``IS_S(A) = Σ_j s_j φ_j(A) / ω_j²`` with ``s_j`` the
    deflection (or strain) mode shape at ``S`` (:meth:`~core.bridge.base.ModalModel.modal_influence_field`).
    It is the exact static response *of the modal model* (what the vehicle–bridge solver
    integrates) and the only option for imported modes (which have no stiffness matrix). It
    converges to the static surface as modes are added: for a beam the deflection error falls like
    ``n⁻³``, the strain error like ``n⁻¹``.

The bridge's own inertia and damping responses, and the static correction of the solver's station
records, are in :mod:`core.responses.rows`.

Units are SI throughout; deflections and loads are downward positive, strain is the bottom-fibre
longitudinal strain, tension positive (see :mod:`core.bridge.base`).
"""
from __future__ import annotations

import collections
import dataclasses
import logging
import threading
import weakref
from typing import Any, Callable, Sequence

import numpy as np

from ..vehicles import contact
from ..bridge import cache as modes_cache
from ..bridge.base import ModalModel
from .stations import Station, station_point
from ..bridge.deck import on_deck

__all__ = [
    "InfluenceSurface",
    "RESPONSES",
    "METHODS",
    "STRAIN_FORMULAS",
    "check_options",
    "clear_influence_cache",
    "influence_matrix",
    "influence_surface",
    "influence_surfaces",
    "static_field",
]

log = logging.getLogger(__name__)

RESPONSES = ("deflection", "strain")
METHODS = ("static", "modal")
STRAIN_FORMULAS = ("exact", "three_node")

_UNITS = {"deflection": "m/N", "strain": "1/N"}

# Number of computed surfaces kept in the in-process cache.
_CACHE_SIZE = 256


def _flat_points(x, y) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    return x.ravel(), y.ravel(), x.shape


class _PatchAveraged:
    """A field averaged over a wheel's contact patch centred on each load point (see :mod:`core.vehicles.contact`).

    A field that can average itself exactly (``patch_average``, the plate's bicubic field) does;
    any other is averaged by Gauss quadrature over the patch.
    """

    def __init__(self, inner, patch: contact.ContactPatch, length: float, width: float):
        self.inner, self.patch, self.length, self.width = inner, patch, float(length), float(width)

    def __call__(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        a, b = self.patch.length_m, self.patch.width_m
        if hasattr(self.inner, "patch_average"):
            return self.inner.patch_average(x, y, a, b)
        out = np.zeros(x.size)
        inside = on_deck(x, y, self.length, self.width)
        if inside.any():
            out[inside] = contact.gauss_patch_average(self.inner, x[inside], y[inside], a, b,
                                                      self.length, self.width)
        return out


# ---------------------------------------------------------------------------------------------
# Public surface object
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class InfluenceSurface:
    """Influence surface of one station: its response to a unit downward load anywhere on the deck.

    Attributes
    ----------
    station : Station
        The measuring point.
    response : {"deflection", "strain"}
        Deflection (m/N, downward positive) or bottom-fibre longitudinal strain (1/N, tension
        positive).
    method : {"static", "modal"}
        How the surface was computed (see the module docstring).
    strain_formula : {"exact", "three_node"}
        Strain definition at the station (only meaningful for ``response="strain"``).
    length_m, width_m : float
        Deck extent (m); ``width_m = 0`` for a beam (``y`` ignored).
    contact_patch : ContactPatch or None
        The tyre patch each value is averaged over (strain on a deck with a width only; see
        :mod:`core.vehicles.contact`); None: point loads.
    """

    station: Station
    response: str
    method: str
    strain_formula: str
    length_m: float
    width_m: float
    _field: Callable[[np.ndarray, np.ndarray], np.ndarray] = dataclasses.field(repr=False, compare=False)
    contact_patch: contact.ContactPatch | None = None

    @property
    def units(self) -> str:
        """Unit of the surface's values: ``"m/N"`` (deflection) or ``"1/N"`` (strain)."""
        return _UNITS[self.response]

    def __call__(self, x, y=None) -> np.ndarray:
        """Surface values at load positions.

        Parameters
        ----------
        x, y : array_like, broadcastable
            Load positions (m). ``y`` may be omitted for a beam (it is ignored there). Points off
            the deck give 0 (a load that is not on the bridge does not act on it).

        Returns
        -------
        ndarray, the broadcast shape of ``x`` and ``y``
            Station response per newton of load (m/N or 1/N).
        """
        if y is None:
            if self.width_m > 0.0:
                raise ValueError("y is required for the influence surface of a deck with a width")
            y = 0.0
        xf, yf, shape = _flat_points(x, y)
        return self._field(xf, yf).reshape(shape)

    def on_grid(self, nx: int = 61, ny: int = 41) -> dict[str, Any]:
        """The surface sampled on a regular grid over the whole deck, ready for a JSON export.

        Parameters
        ----------
        nx, ny : int
            Grid points along x and y (edges included); a beam always has one row (``y = [0]``).

        Returns
        -------
        dict
            ``x`` (list, nx) and ``y`` (list, ny) in m; ``values`` (list of ny lists of nx) in
            :attr:`units`; plus ``station`` (name, x_m, y_m), ``response``, ``method``,
            ``strain_formula`` and ``units``.
        """
        nx = int(nx)
        ny = 1 if self.width_m <= 0.0 else int(ny)
        if nx < 2 or ny < (1 if self.width_m <= 0.0 else 2):
            raise ValueError(f"on_grid needs nx >= 2 (and ny >= 2 on a plate), got nx={nx}, ny={ny}")
        xg = np.linspace(0.0, self.length_m, nx)
        yg = np.zeros(1) if self.width_m <= 0.0 else np.linspace(0.0, self.width_m, ny)
        if hasattr(self._field, "grid"):  # a tensor-product field evaluates a grid faster
            values = self._field.grid(xg, yg)
        else:
            values = self(xg[None, :], yg[:, None])
        return {
            "station": {"name": self.station.name, "x_m": float(self.station.x_m), "y_m": float(self.station.y_m)},
            "response": self.response,
            "method": self.method,
            "strain_formula": self.strain_formula,
            "units": self.units,
            "x": xg.tolist(),
            "y": yg.tolist(),
            "values": np.asarray(values, dtype=float).reshape(ny, nx).tolist(),
        }


# ---------------------------------------------------------------------------------------------
# Cache
# ---------------------------------------------------------------------------------------------

_cache: "collections.OrderedDict[tuple, tuple[Any, Any]]" = collections.OrderedDict()
_cache_lock = threading.Lock()


def clear_influence_cache() -> None:
    """Forget every cached influence surface and static influence vector."""
    with _cache_lock:
        _cache.clear()


def _cached(key: tuple, owner: Any, compute: Callable[[], Any]) -> Any:
    """LRU lookup and fill.

    ``owner`` is the bridge for keys built from its identity (``id``), else None. The entry keeps a
    weak reference to it and is used only while that very object is alive, so a new object that
    happens to get a dead one's id never sees the dead one's surface.
    """
    with _cache_lock:
        hit = _cache.get(key)
        if hit is not None and (hit[0] is None if owner is None else (hit[0] is not None and hit[0]() is owner)):
            _cache.move_to_end(key)
            return hit[1]
    value = compute()
    with _cache_lock:
        _cache[key] = (None if owner is None else weakref.ref(owner), value)
        _cache.move_to_end(key)
        while len(_cache) > _CACHE_SIZE:
            _cache.popitem(last=False)
    return value


def check_options(response: str, method: str | None, strain_formula: str) -> None:
    if response not in RESPONSES:
        raise ValueError(f"response: must be one of {RESPONSES}, got {response!r}")
    if method is not None and method not in METHODS:
        raise ValueError(f"method: must be one of {METHODS}, got {method!r}")
    if strain_formula not in STRAIN_FORMULAS:
        raise ValueError(f"strain_formula: must be one of {STRAIN_FORMULAS}, got {strain_formula!r}")


def static_field(bridge: ModalModel, xs: float, ys: float, response: str, strain_formula: str):
    """The bridge's static influence field of the station at ``(xs, ys)``, cached by content.

    In memory here; on disk beside the bridge's modes when the model came from the modes cache
    (:func:`core.bridge.cache.static_influence_field`).
    """
    sf = strain_formula if response == "strain" else ""
    content = bridge.influence_cache_key()
    key = ("static", content if content is not None else id(bridge), xs, ys, response, sf)
    return _cached(key, None if content is not None else bridge,
                   lambda: modes_cache.static_influence_field(bridge, xs, ys, response, strain_formula))


def _modal_field(bridge: ModalModel, xs: float, ys: float, response: str, strain_formula: str):
    key = ("modal", id(bridge), xs, ys, response, strain_formula if response == "strain" else "")

    def compute():
        weights = bridge.station_row(xs, ys, response, strain_formula) / bridge.omegas**2
        return bridge.modal_influence_field(weights)

    return _cached(key, bridge, compute)


def influence_surface(bridge: ModalModel, station: Station, response: str = "deflection", method: str = "static",
                      strain_formula: str = "exact",
                      contact_patch: contact.ContactPatch | None = contact.DEFAULT_PATCH) -> InfluenceSurface:
    """Influence surface of a station.

    Parameters
    ----------
    bridge : ModalModel
        :class:`~core.bridge.plate.PlateModel`, :class:`~core.bridge.beam.BeamModel` or any other
        modal model (imported modes: ``method="modal"`` only).
    station : Station
        The measuring point (must lie on the deck).
    response : {"deflection", "strain"}
        Deflection (m/N) or bottom-fibre longitudinal strain (1/N, tension positive; needs the
        model's ``bottom_fibre_m`` unless imported strain shapes exist).
    method : {"static", "modal"}
        ``"static"``: from the stiffness (one FE solve for the plate, closed form for the beam);
        ``"modal"``: truncated modal flexibility ``Σ_j s_j φ_j / ω_j²``.
    strain_formula : {"exact", "three_node"}
        Strain at the station from the curvature, or from three deflections one node spacing
        (``bridge.default_strain_spacing_m``; the element length for the plate) apart.
    contact_patch : ContactPatch or None
        Tyre contact patch the load is spread over. Used for strain on a deck with a width, where
        a point load's strain is singular and a point value would depend on the mesh
        (:mod:`core.vehicles.contact`); deflection and beams stay point-load quantities. None: point loads.

    Returns
    -------
    InfluenceSurface

    Raises
    ------
    ValueError
        For an unknown option, a station off the deck, strain without a bottom-fibre distance, or
        ``method="static"`` on a model without a stiffness description (use ``"modal"``).

    Notes
    -----
    Surfaces (and the fields behind them) are cached in-process (LRU of 256 entries) by the model's
    spec (static) or identity (modal), the station, the response, the method, the strain formula
    and the patch.
    """
    check_options(response, method, strain_formula)
    content = bridge.influence_cache_key() if method == "static" else None
    key = ("surface", content if content is not None else id(bridge), station, response, method,
           strain_formula if response == "strain" else "", contact_patch)

    def compute():
        xs, ys = station_point(bridge, station)
        if method == "static":
            field = static_field(bridge, xs, ys, response, strain_formula)
        else:
            field = _modal_field(bridge, xs, ys, response, strain_formula)
        width = float(bridge.width_m)
        patch = contact_patch if contact_patch is not None and contact.averages(response, width) else None
        if patch is not None:
            field = _PatchAveraged(field, patch, bridge.length_m, width)
        return InfluenceSurface(station=station, response=response, method=method, strain_formula=strain_formula,
                                length_m=float(bridge.length_m), width_m=width, _field=field, contact_patch=patch)

    return _cached(key, None if content is not None else bridge, compute)


def influence_surfaces(bridge: ModalModel, fields: Sequence[tuple[Station, str]], strain_formula: str = "exact",
                       contact_patch: contact.ContactPatch | None = contact.DEFAULT_PATCH) -> list[InfluenceSurface]:
    """The static influence surfaces of several ``(station, response)`` pairs (one cache lookup for
    the set: the solver asks for the same stations on every run of a bridge)."""
    fields = tuple(fields)
    content = bridge.influence_cache_key()
    key = ("surfaces", content if content is not None else id(bridge), fields, strain_formula, contact_patch)
    return _cached(key, None if content is not None else bridge, lambda: tuple(
        influence_surface(bridge, station, response=response, method="static", strain_formula=strain_formula,
                          contact_patch=contact_patch) for station, response in fields))


def influence_matrix(surfaces: Sequence[InfluenceSurface], x, y=None) -> np.ndarray:
    """Values of several surfaces at the same load positions.

    Parameters
    ----------
    surfaces : sequence of InfluenceSurface
    x, y : array_like, broadcastable
        Load positions (m); flattened in C order. ``y`` may be omitted for beams.

    Returns
    -------
    ndarray, shape (n_points, n_surfaces)
        Column ``k`` is ``surfaces[k](x, y)`` (m/N or 1/N).

    Notes
    -----
    Fields that know how to evaluate several of themselves at once (the plate's, on one mesh and
    with one contact patch) are evaluated together: one pass over the points for all of them.
    """
    if y is None:
        y = 0.0
    xf, yf, _ = _flat_points(x, y)
    out = np.empty((xf.size, len(surfaces)))
    groups: dict = {}  # fields that can be evaluated together (one mesh, one patch) → their columns
    for k, surface in enumerate(surfaces):
        field, patch = surface._field, None
        if isinstance(field, _PatchAveraged):
            field, patch = field.inner, (field.patch.length_m, field.patch.width_m)
        if hasattr(field, "along_lines"):
            key = (type(field), field.length, field.width, field.nx, field.ny, patch)
            groups.setdefault(key, []).append((k, field))
        else:
            out[:, k] = surface(xf, yf if surface.width_m > 0.0 else None)
    for (kind, *_, patch), members in groups.items():
        values = kind.along_lines([f for _, f in members], xf, yf, patch) if len(members) > 1 else None
        for j, (k, _) in enumerate(members):
            out[:, k] = surfaces[k](xf, yf) if values is None else values[:, j]
    return out
