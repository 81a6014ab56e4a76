"""The modal-file bridge's model: mode shapes given on a grid of deck points, and their validation.

A finite-element program (ANSYS, Abaqus, OpenSees, SAP2000, …) computes the natural modes of a
deck far more faithfully than any closed form. The user samples each **mass-normalised** mode's
vertical deflection at a rectangular grid of deck points (a modal file, :mod:`core.bridge.modal_file`,
``docs/modal-format.md``); :class:`ModalFileModel` interpolates the samples with bicubic splines
(:mod:`core.bridge.spline`) so that they drive the simulation like any other modal model.

Conventions are those of :mod:`core.bridge.base`: ``x`` along the span from 0 to the length,
``y`` across from 0 to the width, deflections downward positive, bottom-fibre strain tension
positive. A grid with a single ``y`` row describes a beam (width 0, ``y`` ignored).
"""
from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from ..errors import CaseError
from .deck import EDGE_TOL, on_deck
from .base import ModalModel
from .spline import GridInterpolant

__all__ = ["FORMAT_ID", "ModalFileModel", "validate_grid_data"]

#: Identifier written into (and accepted from) every modes file.
FORMAT_ID = "axleload.modes/1"

#: Keys a modes file may carry (the file vocabulary, shared by the three formats).
_ARRAY_KEYS = ("frequencies_hz", "x", "y", "shapes", "damping_ratios", "strain_shapes")
_SCALAR_KEYS = ("bottom_fibre_m", "length", "width")
_KNOWN_KEYS = frozenset(_ARRAY_KEYS + _SCALAR_KEYS + ("format",))
#: Free-text keys that are accepted and ignored (keys starting with "_" are ignored too).
_IGNORED_KEYS = frozenset({"comment", "source", "units"})

# A grid end this close to 0 / the length (relative to the extent) counts as lying on it (the
# deck's edge tolerance, so that evaluation points on the edge are kept: core.bridge.deck.on_deck).
_REL_TOL = EDGE_TOL


# ---------------------------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------------------------

def _as_float_array(value, field: str, ndim: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CaseError(field, f"must be numbers (nested lists must be rectangular): {exc}") from None
    if arr.ndim not in ndim:
        want = " or ".join(str(d) for d in ndim)
        raise CaseError(field, f"must be a {want}-dimensional array, got {arr.ndim} dimension(s) {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise CaseError(field, f"must be finite numbers; found {arr[tuple(bad)]} at index {tuple(int(i) for i in bad)}")
    return arr


def _as_scalar(value, field: str, *, positive: bool = False, allow_zero: bool = True) -> float:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise CaseError(field, f"must be a number, got {value!r}") from None
    if arr.size != 1:
        raise CaseError(field, f"must be a single number, got an array of shape {arr.shape}")
    v = float(arr.reshape(()))
    if not math.isfinite(v):
        raise CaseError(field, f"must be a finite number, got {v}")
    if positive and (v < 0.0 or (v == 0.0 and not allow_zero)):
        limit = "> 0" if not allow_zero else ">= 0"
        raise CaseError(field, f"must be {limit}, got {v}")
    return v


def _check_axis(arr: np.ndarray, field: str, name: str, min_points: int, extent: float | None) -> float:
    """Validate a grid axis; return the deck extent it covers (m)."""
    if arr.size < min_points:
        raise CaseError(field, f"needs at least {min_points} grid points along {name}, got {arr.size}")
    if arr.size >= 2:
        steps = np.diff(arr)
        if np.any(steps <= 0.0):
            i = int(np.argmax(steps <= 0.0))
            raise CaseError(
                field,
                f"must be strictly increasing; value {i + 1} ({arr[i + 1]!r}) is not greater than value {i} ({arr[i]!r})",
            )
    span = float(arr[-1] - arr[0])
    tol = _REL_TOL * max(span, 1.0)
    if abs(arr[0]) > tol:
        raise CaseError(
            field,
            f"must start at 0 (the deck edge), got {arr[0]!r}; shift the FE coordinates so that the deck starts at {name} = 0",
        )
    if extent is not None and abs(arr[-1] - extent) > _REL_TOL * max(extent, 1.0):
        raise CaseError(field, f"must end at the deck edge {name} = {extent!r} m, got {arr[-1]!r}")
    return float(arr[-1]) if extent is None else float(extent)


def validate_grid_data(data: Mapping[str, Any], field: str, *, n_modes: int | None = None, damping_ratio: float | None = None) -> dict:
    """Check and normalise modes data given with the file keys.

    Returns a dict with ``frequencies_hz, damping_ratios, x, y, shapes (n_modes, ny, nx),
    strain_shapes or None, bottom_fibre_m or None, length_m, width_m`` as float arrays/values.
    """
    f = lambda key: f"{field}.{key}"  # noqa: E731 - tiny local helper
    unknown = [k for k in data if k not in _KNOWN_KEYS and k not in _IGNORED_KEYS and not str(k).startswith("_")]
    if unknown:
        raise CaseError(
            f(str(unknown[0])),
            f"unknown key; a modes file may hold {', '.join(sorted(_KNOWN_KEYS))} (keys starting with '_' are ignored)",
        )
    fmt = data.get("format")
    if fmt is not None:
        fmt = str(np.asarray(fmt).reshape(()) if isinstance(fmt, np.ndarray) else fmt)
        if fmt != FORMAT_ID:
            raise CaseError(f("format"), f"unsupported format {fmt!r}; this version reads {FORMAT_ID!r}")
    for key in ("frequencies_hz", "x", "shapes"):
        if data.get(key) is None:
            raise CaseError(f(key), "is required")

    freqs = _as_float_array(data["frequencies_hz"], f("frequencies_hz"), (1,))
    if freqs.size == 0:
        raise CaseError(f("frequencies_hz"), "must list at least one mode")
    if np.any(freqs <= 0.0):
        i = int(np.argmax(freqs <= 0.0))
        raise CaseError(f("frequencies_hz"), f"must be > 0 Hz; mode {i + 1} has {freqs[i]!r} Hz (rigid-body modes are not allowed)")
    if np.any(np.diff(freqs) < 0.0):
        i = int(np.argmax(np.diff(freqs) < 0.0))
        raise CaseError(
            f("frequencies_hz"),
            f"must be in ascending order; mode {i + 2} ({freqs[i + 1]!r} Hz) is lower than mode {i + 1} ({freqs[i]!r} Hz)",
        )
    total = freqs.size

    length = None if data.get("length") is None else _as_scalar(data["length"], f("length"), positive=True, allow_zero=False)
    width = None if data.get("width") is None else _as_scalar(data["width"], f("width"), positive=True)

    x = _as_float_array(data["x"], f("x"), (1,))
    length_m = _check_axis(x, f("x"), "x", 4, length)
    y_raw = data.get("y")
    y = np.zeros(1) if y_raw is None else _as_float_array(y_raw, f("y"), (1,))
    if y.size == 0:
        raise CaseError(f("y"), "must hold at least one value (one value: a beam)")
    if y.size == 1:
        if width not in (None, 0.0):
            raise CaseError(f("width"), f"must be 0 (or absent) for a beam-like file with a single y row, got {width!r}")
        width_m = 0.0
        y = np.zeros(1)
    else:
        width_m = _check_axis(y, f("y"), "y", 2, width)
        if width_m <= 0.0:
            raise CaseError(f("width"), "must be > 0 when the grid has several y rows")
    ny, nx = y.size, x.size

    def grid_array(key: str) -> np.ndarray:
        arr = _as_float_array(data[key], f(key), (2, 3))
        if arr.ndim == 2:
            if ny != 1:
                raise CaseError(f(key), f"must have shape (n_modes, ny, nx) = ({total}, {ny}, {nx}), got {arr.shape}")
            arr = arr[:, None, :]
        if arr.shape != (total, ny, nx):
            raise CaseError(
                f(key),
                f"must have shape (n_modes, ny, nx) = ({total}, {ny}, {nx}) to match frequencies_hz, y and x; got {arr.shape}",
            )
        return arr

    shapes = grid_array("shapes")
    peak = np.max(np.abs(shapes), axis=(1, 2))
    if np.any(peak == 0.0):
        raise CaseError(f("shapes"), f"mode {int(np.argmax(peak == 0.0)) + 1} is zero everywhere")
    strain = None if data.get("strain_shapes") is None else grid_array("strain_shapes")

    if data.get("damping_ratios") is not None:
        damping = _as_float_array(data["damping_ratios"], f("damping_ratios"), (0, 1))
        if damping.ndim == 1 and damping.size != total:
            raise CaseError(f("damping_ratios"), f"must have one value per mode ({total}), got {damping.size}")
        damping = np.broadcast_to(damping, (total,)).astype(float)
        damping_field = f("damping_ratios")
    else:
        damping = np.full(total, 0.0 if damping_ratio is None else float(damping_ratio))
        damping_field = "bridge.damping_ratio"
    if np.any((damping < 0.0) | (damping >= 1.0)):
        i = int(np.argmax((damping < 0.0) | (damping >= 1.0)))
        raise CaseError(damping_field, f"must lie in [0, 1) (fraction of critical); mode {i + 1} has {damping[i]!r}")

    bottom = data.get("bottom_fibre_m")
    bottom = None if bottom is None else _as_scalar(bottom, f("bottom_fibre_m"), positive=True, allow_zero=False)

    if n_modes is not None:
        if isinstance(n_modes, bool) or int(n_modes) != n_modes or not 1 <= int(n_modes) <= total:
            raise CaseError("bridge.n_modes", f"must be an integer from 1 to the {total} modes available, got {n_modes!r}")
        k = int(n_modes)
        freqs, damping, shapes = freqs[:k], damping[:k], shapes[:k]
        strain = None if strain is None else strain[:k]

    return dict(
        frequencies_hz=freqs.copy(),
        damping_ratios=damping.copy(),
        x=x.copy(),
        y=y.copy(),
        shapes=np.ascontiguousarray(shapes),
        strain_shapes=None if strain is None else np.ascontiguousarray(strain),
        bottom_fibre_m=bottom,
        length_m=length_m,
        width_m=width_m,
    )


# ---------------------------------------------------------------------------------------------
# The model
# ---------------------------------------------------------------------------------------------

class ModalFileModel(ModalModel):
    """Mode shapes given on a rectangular grid of deck points, interpolated by bicubic splines.

    Each mode's samples are interpolated with a tensor-product cubic spline (not-a-knot end
    conditions, as :func:`scipy.interpolate.make_interp_spline` builds them) in ``x`` and ``y``.
    The spline passes through every sample and is twice continuously differentiable, so slopes
    ``∂φ/∂x`` and curvatures ``∂²φ/∂x²`` exist everywhere. With fewer than four rows across the
    deck the y direction uses the highest degree the rows allow (linear for two, quadratic for
    three); a single row is a beam.

    The spline coefficients of all modes, and of their first two x-derivatives, are computed
    once; evaluating ``n`` points is one sparse matrix (16 non-zeros per row) times a dense
    coefficient matrix, independent of how many modes there are except for the final product.

    Parameters
    ----------
    frequencies_hz : array_like, shape (n_modes,)
        Undamped natural frequencies (Hz), positive and ascending (repeated values are allowed
        for degenerate mode pairs).
    x : array_like, shape (nx,)
        Grid lines along the span (m), strictly increasing from 0 to the deck length; nx >= 4.
    y : array_like, shape (ny,) or None
        Grid lines across the deck (m), strictly increasing from 0 to the width. ``None`` or a
        single value makes a beam (width 0, ``y`` ignored).
    shapes : array_like, shape (n_modes, ny, nx) (or (n_modes, nx) for a beam)
        Mass-normalised vertical deflections, downward positive, ``shapes[j, iy, ix]`` at
        ``(x[ix], y[iy])`` (m per unit modal coordinate, i.e. kg^-½).
    damping_ratios : float or array_like, shape (n_modes,)
        Modal damping ratios in [0, 1) (fraction of critical).
    strain_shapes : array_like, shape like ``shapes``, optional
        Bottom-fibre longitudinal strain per unit modal coordinate, tension positive. When
        given, :meth:`strains` interpolates these instead of differentiating the deflections.
    bottom_fibre_m : float, optional
        Neutral axis to bottom fibre (m); lets :meth:`strains` differentiate the deflections
        when no strain shapes are given.
    length_m, width_m : float, optional
        Deck extent (m); default to the last grid line. When given they must equal it.
    field : str
        Dotted prefix naming the data in error messages, e.g. ``"bridge.modes"``.

    Raises
    ------
    core.errors.CaseError
        (a ``ValueError``) naming the offending field and the limit it broke.

    Notes
    -----
    Points off the deck (beyond a relative tolerance of 1e-9) get zero mode shapes: a load that
    is not on the bridge excites none of its modes. The model's arrays are read-only because a
    model may be shared between callers through the modal cache.
    """

    def __init__(
        self,
        frequencies_hz,
        x,
        y,
        shapes,
        damping_ratios=0.0,
        strain_shapes=None,
        bottom_fibre_m: float | None = None,
        length_m: float | None = None,
        width_m: float | None = None,
        *,
        field: str = "bridge.modes",
    ):
        data = {
            "frequencies_hz": frequencies_hz,
            "x": x,
            "y": y,
            "shapes": shapes,
            "damping_ratios": damping_ratios,
            "strain_shapes": strain_shapes,
            "bottom_fibre_m": bottom_fibre_m,
            "length": length_m,
            "width": width_m,
        }
        self._init_validated(validate_grid_data(data, field))

    @classmethod
    def from_grid_data(
        cls,
        data: Mapping[str, Any],
        *,
        field: str = "bridge.modes",
        n_modes: int | None = None,
        damping_ratio: float | None = None,
    ) -> "ModalFileModel":
        """Build a model from a mapping with the file keys (see ``docs/modal-format.md``).

        Parameters
        ----------
        data : mapping
            ``frequencies_hz``, ``x``, ``shapes`` and optionally ``y``, ``damping_ratios``,
            ``strain_shapes``, ``bottom_fibre_m``, ``length``, ``width``, ``format``.
        field : str
            Dotted prefix for error messages.
        n_modes : int, optional
            Keep only the first ``n_modes`` modes.
        damping_ratio : float, optional
            Damping ratio of every mode when ``data`` has no ``damping_ratios`` (default 0).
        """
        self = cls.__new__(cls)
        self._init_validated(validate_grid_data(data, field, n_modes=n_modes, damping_ratio=damping_ratio))
        return self

    def _init_validated(self, v: dict) -> None:
        for key in ("frequencies_hz", "damping_ratios", "x", "y", "shapes"):
            v[key].flags.writeable = False
        if v["strain_shapes"] is not None:
            v["strain_shapes"].flags.writeable = False
        self.frequencies_hz = v["frequencies_hz"]
        self.damping_ratios = v["damping_ratios"]
        self.length_m = float(v["length_m"])
        self.width_m = float(v["width_m"])
        self.bottom_fibre_m = v["bottom_fibre_m"]
        self._x = v["x"]
        self._y = v["y"]
        self._shapes = v["shapes"]
        self._strain_shapes = v["strain_shapes"]
        self._interp = GridInterpolant(self._x, self._y, self._shapes, self._strain_shapes)

    # -- grid data -------------------------------------------------------------------------

    @property
    def x_grid(self) -> np.ndarray:
        """Grid lines along the span (m), shape (nx,)."""
        return self._x

    @property
    def y_grid(self) -> np.ndarray:
        """Grid lines across the deck (m), shape (ny,); ``[0.]`` for a beam."""
        return self._y

    @property
    def grid_shapes(self) -> np.ndarray:
        """The deflection samples, shape (n_modes, ny, nx)."""
        return self._shapes

    @property
    def grid_strain_shapes(self) -> np.ndarray | None:
        """The strain samples, shape (n_modes, ny, nx), or ``None``."""
        return self._strain_shapes

    @property
    def is_beam(self) -> bool:
        """True when the grid has a single row across (width 0, ``y`` ignored)."""
        return self._y.size == 1

    def grid_data(self) -> dict[str, Any]:
        """The model's data under the file keys, ready for :func:`write_modes`."""
        data: dict[str, Any] = {
            "frequencies_hz": self.frequencies_hz,
            "damping_ratios": self.damping_ratios,
            "x": self._x,
            "y": self._y,
            "shapes": self._shapes,
            "length": self.length_m,
            "width": self.width_m,
        }
        if self._strain_shapes is not None:
            data["strain_shapes"] = self._strain_shapes
        if self.bottom_fibre_m is not None:
            data["bottom_fibre_m"] = self.bottom_fibre_m
        return data

    # -- evaluation ------------------------------------------------------------------------

    def _points(self, x, y):
        """Flatten, clamp and mask the evaluation points."""
        x = np.asarray(x, dtype=float)
        if self.is_beam or y is None:
            if not self.is_beam:
                raise ValueError("y is required for a model with a width")
            x = x.ravel()
            y = None
        else:
            x, y = np.broadcast_arrays(x, np.asarray(y, dtype=float))
            x, y = x.ravel(), y.ravel()
        keep = on_deck(x, y, self.length_m, self.width_m if y is not None else 0.0)
        xc = np.clip(x, 0.0, self.length_m)
        yc = None if y is None else np.clip(y, 0.0, self.width_m)
        # NaN coordinates fail the comparisons above and are treated as off the deck.
        xc = np.where(keep, xc, 0.0)
        if yc is not None:
            yc = np.where(keep, yc, 0.0)
        return xc, yc, (None if keep.all() else keep.astype(float))

    def shapes(self, x, y=None, dx_order: int = 0) -> np.ndarray:
        """Interpolated mode shapes or their x-derivatives at deck points.

        Parameters
        ----------
        x, y : array_like, broadcastable to a common shape
            Deck coordinates (m); ``y`` is ignored (and may be omitted) for a beam. The points
            are flattened in C order.
        dx_order : {0, 1, 2}
            0: deflection (kg^-½), 1: slope ∂φ/∂x (kg^-½/m), 2: curvature ∂²φ/∂x² (kg^-½/m²).

        Returns
        -------
        ndarray, shape (n_points, n_modes)
            Zero rows for points off the deck.
        """
        if dx_order not in (0, 1, 2):
            raise ValueError(f"dx_order must be 0, 1 or 2, got {dx_order!r}")
        xc, yc, keep = self._points(x, y)
        ybasis = None if yc is None else self._interp.y_basis(yc)
        return self._interp.evaluate(self._interp.deflection[dx_order], xc, ybasis, keep)

    def gives_strain(self, strain_formula: str = "exact") -> bool:
        """Strain from the file's strain shapes (exact formula) or from the bottom-fibre distance."""
        if strain_formula == "exact" and self._interp.strain is not None:
            return True
        return self.bottom_fibre_m is not None

    def strains(self, x, y=None) -> np.ndarray:
        """Bottom-fibre longitudinal strain mode shapes (tension positive), shape (n_points, n_modes).

        Interpolates the file's strain shapes when it has them; otherwise ``−c ∂²φ/∂x²`` from
        the deflection spline, which needs ``bottom_fibre_m``.
        """
        if self._interp.strain is None:
            return super().strains(x, y)
        xc, yc, keep = self._points(x, y)
        ybasis = None if yc is None else self._interp.y_basis(yc)
        return self._interp.evaluate(self._interp.strain[0], xc, ybasis, keep)

    @property
    def default_strain_spacing_m(self) -> float:
        """Mean grid spacing along x (m): the node spacing of the exported mesh."""
        return self.length_m / (self._x.size - 1)

    def __repr__(self) -> str:
        kind = "beam" if self.is_beam else f"{self._y.size}×{self._x.size} grid"
        return (
            f"ModalFileModel({self.n_modes} modes, {kind}, length {self.length_m} m, width {self.width_m} m, "
            f"{self.frequencies_hz[0]:.4g}–{self.frequencies_hz[-1]:.4g} Hz)"
        )
