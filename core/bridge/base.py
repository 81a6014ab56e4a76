"""The modal description of a bridge deck, which is all the vehicle–bridge solver needs.

Conventions (used by every implementation):

* Deck plane: ``x`` along the span (0..length_m), ``y`` across the width (0..width_m); a beam has
  ``width_m == 0`` and ignores ``y``.
* Mode shapes are **mass-normalised** (``Φᵀ M Φ = I``) vertical deflections, **downward positive**
  (m per unit modal coordinate, i.e. m/(kg^½·m)); a downward point load ``P`` excites mode ``j``
  with generalised force ``φ_j(x, y) · P``.
* Strain mode shapes give the **bottom-fibre longitudinal strain, tension positive**, per unit modal
  coordinate: ``ε_j = −c · ∂²φ_j/∂x²`` with ``c`` the distance from the neutral axis to the bottom
  fibre (sagging, i.e. ``∂²w/∂x² < 0`` with ``w`` downward, gives tension).
"""
from __future__ import annotations

import abc
import threading

import numpy as np

from .deck import on_deck

_ROWS_LOCK = threading.Lock()  # models are shared between job threads


class ModalModel(abc.ABC):
    """Modal properties of a bridge and its mode shapes evaluable at any deck point.

    Attributes
    ----------
    frequencies_hz : ndarray, shape (n_modes,)
        Undamped natural frequencies (Hz), ascending.
    damping_ratios : ndarray, shape (n_modes,)
        Modal damping ratios (fraction of critical).
    length_m, width_m : float
        Deck extent along and across the span (m); ``width_m = 0`` for a beam.
    bottom_fibre_m : float or None
        Distance from the neutral axis to the bottom fibre (m), used for strain; ``None`` when
        the model cannot give strain.
    """

    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    length_m: float
    width_m: float
    bottom_fibre_m: float | None

    @property
    def n_modes(self) -> int:
        return int(self.frequencies_hz.size)

    @property
    def omegas(self) -> np.ndarray:
        """Circular natural frequencies (rad/s)."""
        return 2.0 * np.pi * np.asarray(self.frequencies_hz, dtype=float)

    @abc.abstractmethod
    def shapes(self, x, y, dx_order: int = 0) -> np.ndarray:
        """Mode shapes (or their ``dx_order``-th derivative along x) at deck points.

        Parameters
        ----------
        x, y : array_like, broadcastable to shape (n_points,)
            Deck coordinates (m). Points must lie on the deck (see :meth:`on_deck`).
        dx_order : {0, 1, 2}
            0: deflection mode shapes; 1: slope ∂φ/∂x (1/m); 2: curvature ∂²φ/∂x² (1/m²).

        Returns
        -------
        ndarray, shape (n_points, n_modes)
        """

    def shapes_and_slopes(self, x, y, out=None) -> tuple[np.ndarray, np.ndarray]:
        """Mode shapes and their slopes ∂φ/∂x (1/m) at the same deck points, each (n_points, n_modes).

        What the solver tabulates under every wheel at every step; a model that can share work
        between the two (the beam's sines and cosines) overrides this. ``out``: two C-contiguous
        (n_points, n_modes) arrays to fill and return (the solver's own tables, saving a copy).
        """
        phi, slope = self.shapes(x, y), self.shapes(x, y, dx_order=1)
        if out is None:
            return phi, slope
        out[0][...] = phi
        out[1][...] = slope
        return out

    def gives_strain(self, strain_formula: str = "exact") -> bool:
        """Whether the model gives bottom-fibre strain by this formula (the check ``run`` and ``identify`` share).

        ``"exact"`` needs the bottom-fibre distance (curvature × c); ``"three_node"`` forms strain from
        deflections and needs it too. Imported modes with their own strain shapes override this.
        """
        return self.bottom_fibre_m is not None

    def no_strain_reason(self) -> str:
        """Why :meth:`gives_strain` is False, in words, for an error message."""
        return ("this bridge model gives no strain: it needs a bottom-fibre distance (a beam's "
                "bottom_fibre_distance, a modal file's bottom_fibre_m) or, in a modal file, strain_shapes")

    def strains(self, x, y) -> np.ndarray:
        """Bottom-fibre longitudinal strain mode shapes (tension positive), shape (n_points, n_modes)."""
        if self.bottom_fibre_m is None:
            raise ValueError("this bridge model has no bottom-fibre distance, so it cannot give strain")
        return -self.bottom_fibre_m * self.shapes(x, y, dx_order=2)

    def strains_three_node(self, x, y, spacing_m: float) -> np.ndarray:
        """Strain from three deflections along x (the paper's eq. 22 approximation).

        ``ε ≈ −c · (φ(x − s) − 2 φ(x) + φ(x + s)) / s²`` with ``s`` the node spacing (m).
        """
        if self.bottom_fibre_m is None:
            raise ValueError("this bridge model has no bottom-fibre distance, so it cannot give strain")
        x = np.atleast_1d(np.asarray(x, dtype=float))
        y = np.broadcast_to(np.asarray(y, dtype=float), x.shape)
        s = float(spacing_m)
        lo = np.clip(x - s, 0.0, self.length_m)
        hi = np.clip(x + s, 0.0, self.length_m)
        second = (self.shapes(lo, y) - 2.0 * self.shapes(x, y) + self.shapes(hi, y)) / s**2
        return -self.bottom_fibre_m * second

    def on_deck(self, x, y) -> np.ndarray:
        """Boolean mask of the points that lie on the deck (edges included; :func:`core.bridge.deck.on_deck`)."""
        return on_deck(x, y, self.length_m, self.width_m)

    # -- influence fields ------------------------------------------------------------------------
    #: Whether the model knows its static stiffness: then it gives static influence fields
    #: (:meth:`static_influence_field`) and the solver adds the static correction of the modes left
    #: out. Models built from mode shapes alone (imported modes) do not.
    has_static_stiffness: bool = False

    def static_influence_field(self, xs: float, ys: float, response: str, strain_formula: str):
        """The static influence field of a station at ``(xs, ys)``: a callable ``field(x, y)``.

        ``field`` takes flat arrays of load positions (m) and returns the station's response per
        newton at each (m/N for ``response="deflection"``, 1/N for ``"strain"``), zero off the deck;
        it may also have ``grid(xg, yg)`` giving the values on a tensor grid, shape (ny, nx).
        ``strain_formula`` is "exact" or "three_node" (see :mod:`core.responses.influence`). Models with
        :attr:`has_static_stiffness` implement this; :mod:`core.responses.influence` caches the result by
        :meth:`influence_cache_key`.
        """
        raise ValueError(
            f"method='static' needs a stiffness description of the bridge, which a {type(self).__name__} "
            "(e.g. imported mode shapes) does not have; use method='modal' (truncated modal flexibility)"
        )

    def modal_influence_field(self, weights: np.ndarray):
        """The field ``Σ_j w_j φ_j(x, y)`` as a callable on flat arrays (zero off the deck).

        A model may override this with a faster evaluator of the same sum (the plate does).
        """
        return ModalSumField(self, weights)

    def influence_cache_key(self):
        """A hashable key of the model's content for caching its static fields, or None.

        None (the default unless the model has a frozen ``spec``) caches by the object's identity.
        """
        return getattr(self, "spec", None)

    def bottom_fibre(self) -> float:
        """Neutral axis to bottom fibre (m); ValueError when the model cannot give strain."""
        if self.bottom_fibre_m is None:
            raise ValueError("this bridge model has no bottom-fibre distance (bottom_fibre_m), so it cannot give strain")
        return float(self.bottom_fibre_m)

    def station_rows(self, x, y, kind: str = "deflection") -> np.ndarray:
        """Mode-shape rows at a few fixed points (stations), shape (n_points, n_modes); cached.

        ``kind``: "deflection", "strain" or "strain_three_node". Stations are evaluated again on
        every run of the same bridge; the cache (per model, bounded) saves rebuilding the
        interpolation for a handful of points each time. The returned array is read-only.
        """
        x = np.atleast_1d(np.asarray(x, dtype=float))
        y = np.broadcast_to(np.asarray(y, dtype=float), x.shape)
        key = (kind, x.tobytes(), y.tobytes())
        with _ROWS_LOCK:
            cache = self.__dict__.setdefault("_station_row_cache", {})
            rows = cache.get(key)
        if rows is None:
            if kind == "deflection":
                rows = self.shapes(x, y)
            elif kind == "strain":
                rows = self.strains(x, y)
            elif kind == "strain_three_node":
                rows = self.strains_three_node(x, y, self.default_strain_spacing_m)
            else:
                raise ValueError(f"kind must be deflection, strain or strain_three_node, got {kind!r}")
            rows = np.array(rows, dtype=float)
            rows.flags.writeable = False
            with _ROWS_LOCK:
                if len(cache) >= 256:
                    cache.pop(next(iter(cache)), None)
                cache[key] = rows
        return rows

    def station_row(self, xs: float, ys: float, response: str, strain_formula: str = "exact") -> np.ndarray:
        """Mode shapes of ``response`` at one station, shape (n_modes,), as the solver's records form it.

        ``response`` is "deflection" or "strain"; ``strain_formula`` "exact" or "three_node".
        """
        kind = station_row_kind(response, strain_formula)
        return self.station_rows(np.array([xs]), np.array([ys]), kind).reshape(-1)

    @property
    def default_strain_spacing_m(self) -> float:
        """Node spacing the three-node strain formula uses by default (m)."""
        return self.length_m / 48.0


def station_row_kind(response: str, strain_formula: str) -> str:
    """The :meth:`ModalModel.station_rows` kind of a response formed with a strain formula."""
    if response == "deflection":
        return "deflection"
    return "strain_three_node" if strain_formula == "three_node" else "strain"


class ModalSumField:
    """``Σ_j w_j φ_j(x, y)`` through the model's own :meth:`~ModalModel.shapes` (any model)."""

    def __init__(self, bridge: ModalModel, weights: np.ndarray):
        self.bridge = bridge
        self.weights = np.asarray(weights, dtype=float)
        self.weights.flags.writeable = False

    def __call__(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        b = self.bridge
        out = np.zeros(x.size)
        inside = on_deck(x, y, b.length_m, b.width_m)
        if inside.any():
            xi = np.clip(x[inside], 0.0, b.length_m)
            yi = np.clip(y[inside], 0.0, b.width_m) if b.width_m > 0.0 else np.zeros(xi.size)
            out[inside] = np.asarray(b.shapes(xi, yi)) @ self.weights
        return out
