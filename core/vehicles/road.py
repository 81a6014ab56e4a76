"""Road profiles: what the wheels run over, on ``[x_min, x_max]`` (m, elevation upward positive).

A smooth road, a random profile realised from a :class:`~core.vehicles.roughness.RoughnessSpec`
(evaluated by cubic interpolation of its harmonic series on a fine grid), or a measured profile
given as samples. :func:`generate_profile` builds the one a simulation uses.
"""
from __future__ import annotations

import abc
import logging
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import CaseError
from . import _kernels
from .roughness import RoughnessSpec, _node_transform

logger = logging.getLogger(__name__)


# --------------------------------------------------------------------------------------------
# Profiles
# --------------------------------------------------------------------------------------------
class RoadProfile(abc.ABC):
    """A road profile defined on ``[x_min, x_max]`` (m).

    Subclasses implement :meth:`evaluate`. All evaluations accept any array shape and return
    arrays of the same shape (a 0-d input gives a numpy scalar).

    Attributes
    ----------
    x_min, x_max : float
        Interval (m) on which the profile may be evaluated (possibly infinite).
    """

    x_min: float
    x_max: float

    def covers(self, x_lo: float, x_hi: float) -> bool:
        """True when ``[x_lo, x_hi]`` (m) lies inside the profile's interval."""
        return bool(self.x_min <= x_lo and x_hi <= self.x_max)

    def _check(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.size and not np.all((x >= self.x_min) & (x <= self.x_max)):
            bad = x[~((x >= self.x_min) & (x <= self.x_max))]
            raise ValueError(
                f"road profile evaluated at x = {bad.flat[0]!r} m, outside its interval "
                f"[{self.x_min}, {self.x_max}] m ({bad.size} point(s) outside)")
        return x

    @abc.abstractmethod
    def evaluate(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Elevation (m, upward positive) and slope dr/dx (dimensionless) at ``x`` (m).

        Raises
        ------
        ValueError
            When any ``x`` is outside ``[x_min, x_max]`` (or NaN).
        """

    def elevation(self, x) -> np.ndarray:
        """Elevation r(x) (m, upward positive) at positions ``x`` (m); see :meth:`evaluate`."""
        return self.evaluate(x)[0]

    def slope(self, x) -> np.ndarray:
        """Slope dr/dx (dimensionless) at positions ``x`` (m); see :meth:`evaluate`."""
        return self.evaluate(x)[1]


def _shaped(values: np.ndarray, shape) -> np.ndarray:
    values = values.reshape(shape)
    return values[()] if values.ndim == 0 else values


@dataclass(frozen=True, eq=False)
class SmoothProfile(RoadProfile):
    """A perfectly smooth road: zero elevation and slope on ``[x_min, x_max]`` (default: all x)."""

    x_min: float = -math.inf
    x_max: float = math.inf

    def evaluate(self, x):
        x = self._check(x)
        zero = np.zeros(x.shape)
        return _shaped(zero, x.shape), _shaped(zero.copy(), x.shape)

    def elevation(self, x):
        x = self._check(x)
        return _shaped(np.zeros(x.shape), x.shape)

    def slope(self, x):
        return self.elevation(x)


def smooth_profile() -> SmoothProfile:
    """The smooth road: zero elevation and slope everywhere (covers every interval)."""
    return SmoothProfile()


@dataclass(frozen=True, eq=False)
class RandomProfile(RoadProfile):
    """A window of a random profile: cubic Hermite interpolation of exact node values/slopes.

    Attributes
    ----------
    spec : RoughnessSpec
        The generating spec (with its seed resolved).
    first_node : int
        Global index of the first node; node ``i`` of the window is at ``(first_node + i)·h``.
    spacing : float
        Node spacing h (m).
    values, slopes : ndarray, shape (n_nodes,)
        Exact series elevation (m) and slope at the nodes.
    """

    spec: RoughnessSpec
    first_node: int
    spacing: float
    values: np.ndarray = field(repr=False)
    slopes: np.ndarray = field(repr=False)
    x_min: float = field(init=False)
    x_max: float = field(init=False)

    def __post_init__(self):
        object.__setattr__(self, "x_min", self.first_node * self.spacing)
        object.__setattr__(self, "x_max", (self.first_node + self.values.size - 1) * self.spacing)
        # Per-cell polynomial in the local coordinate t ∈ [0, 1]:
        # r = r0 + t·(h s0 + t·(a + t·b)),  a = 3Δr − 2h s0 − h s1,  b = h s0 + h s1 − 2Δr.
        h = self.spacing
        r0, r1 = self.values[:-1], self.values[1:]
        hs0, hs1 = h * self.slopes[:-1], h * self.slopes[1:]
        dr = r1 - r0
        a = 3.0 * dr - 2.0 * hs0 - hs1
        b = hs0 + hs1 - 2.0 * dr
        self.values.flags.writeable = False
        self.slopes.flags.writeable = False
        object.__setattr__(self, "_cubic", np.stack([r0, hs0, a, b]))
        object.__setattr__(self, "_quadratic", np.stack([hs0, 2.0 * a, 3.0 * b]) / h)

    def _locate(self, x):
        g = x / self.spacing            # global grid coordinate: window-independent
        i = np.clip(np.floor(g).astype(np.int64) - self.first_node, 0, self.values.size - 2)
        # Local coordinate in the cell; clipping only matters at the interval ends (rounding).
        t = g - (i + self.first_node)
        return i, t

    def evaluate(self, x):
        x = np.asarray(x, dtype=float)
        flat = np.ascontiguousarray(x.ravel())
        values, slopes = np.empty(flat.size), np.empty(flat.size)
        # One compiled pass: the same cell, local coordinate and Horner sums as elevation()/slope().
        if _kernels.cubic_cells(self._cubic, self._quadratic, int(self.first_node), float(self.spacing),
                                float(self.x_min), float(self.x_max), flat, values, slopes) >= 0:
            self._check(x)  # raises, naming the first point outside
        return _shaped(values, x.shape), _shaped(slopes, x.shape)

    def elevation(self, x):
        x = self._check(x)
        return _shaped(self._elevation_cells(*self._locate(x.ravel())), x.shape)

    def slope(self, x):
        """Slope (dimensionless): the exact derivative of the cubic Hermite interpolant."""
        x = self._check(x)
        return _shaped(self._slope_cells(*self._locate(x.ravel())), x.shape)

    def _elevation_cells(self, i, t):
        c = np.take(self._cubic, i, axis=1)
        return c[0] + t * (c[1] + t * (c[2] + t * c[3]))

    def _slope_cells(self, i, t):
        d = np.take(self._quadratic, i, axis=1)
        return d[0] + t * (d[1] + t * d[2])


def generate_profile(spec: RoughnessSpec, x_min: float, x_max: float) -> RoadProfile:
    """Random road profile covering at least ``[x_min, x_max]`` (m).

    The elevation at a given ``x`` depends only on ``spec`` (its seed included), never on the
    interval asked for. See the module docstring for the method, its accuracy and its cost.

    Parameters
    ----------
    spec : RoughnessSpec
        Roughness, band, seed and resolution. A smooth spec (``phi0_m3 == 0``) gives
        :func:`smooth_profile`.
    x_min, x_max : float
        Interval (m) that must be covered, ``x_min <= x_max``, both finite.

    Returns
    -------
    RoadProfile
        Its ``x_min``/``x_max`` are the covered node extent, which contains the requested
        interval (with about one node spacing of margin on each side).
    """
    x_min, x_max = float(x_min), float(x_max)
    if not (math.isfinite(x_min) and math.isfinite(x_max)) or x_min > x_max:
        raise ValueError(f"road interval must be finite with x_min <= x_max, got "
                         f"[{x_min}, {x_max}] m")
    if spec.is_smooth:
        return smooth_profile()
    if x_max - x_min > spec.repeat_length:
        logger.warning("road interval [%g, %g] m is longer than the profile's repeat length "
                       "1/delta_n = %g m: the roughness repeats (with a sign flip); decrease "
                       "delta_n to avoid it", x_min, x_max, spec.repeat_length)
    q = _node_transform(spec)
    M = q.size
    h = spec.node_spacing
    first = int(math.floor(x_min / h)) - 1
    last = int(math.ceil(x_max / h)) + 1
    k = np.arange(first, last + 1, dtype=np.int64)
    # exp(iπ k/M) with the argument reduced modulo 2π for accuracy at large |k|.
    nodes = np.exp((1j * math.pi / M) * np.mod(k, 2 * M)) * q[np.mod(k, M)]
    profile = RandomProfile(spec, first, h, np.ascontiguousarray(nodes.real),
                            np.ascontiguousarray(nodes.imag))
    logger.debug("road profile: seed=%d, %d harmonics, FFT length %d, %d nodes (h=%.4g m) "
                 "over [%g, %g] m", spec.seed, spec.n_harmonics, M, k.size, h,
                 profile.x_min, profile.x_max)
    return profile


@dataclass(frozen=True, eq=False)
class SampledProfile(RoadProfile):
    """A user-given profile, linearly interpolated between samples.

    Attributes
    ----------
    x : ndarray, shape (n,)
        Sample positions (m), strictly increasing.
    values : ndarray, shape (n,)
        Elevations (m, upward positive).
    """

    x: np.ndarray = field(repr=False)
    values: np.ndarray = field(repr=False)
    x_min: float = field(init=False)
    x_max: float = field(init=False)

    def __post_init__(self):
        object.__setattr__(self, "x_min", float(self.x[0]))
        object.__setattr__(self, "x_max", float(self.x[-1]))
        object.__setattr__(self, "_segment_slopes", np.diff(self.values) / np.diff(self.x))

    def evaluate(self, x):
        x = self._check(x)
        elevation = np.interp(x, self.x, self.values)
        return _shaped(np.asarray(elevation, dtype=float), x.shape), self.slope(x)

    def elevation(self, x):
        x = self._check(x)
        return _shaped(np.asarray(np.interp(x, self.x, self.values), dtype=float), x.shape)

    def slope(self, x):
        """Slope of the linear interpolant (dimensionless): at a sample point, that of the
        segment to its right (of the last segment at ``x_max``)."""
        x = self._check(x)
        seg = np.clip(np.searchsorted(self.x, x, side="right") - 1, 0, self.x.size - 2)
        return _shaped(np.asarray(self._segment_slopes[seg], dtype=float), x.shape)


def profile_from_samples(x, elevation) -> SampledProfile:
    """User-given road profile, linearly interpolated.

    Parameters
    ----------
    x : array_like, shape (n,)
        Positions (m), strictly increasing, finite, ``n >= 2``.
    elevation : array_like, shape (n,)
        Elevations (m, upward positive), finite.

    Returns
    -------
    SampledProfile
        Covers exactly ``[x[0], x[-1]]``; slope is piecewise constant.

    Raises
    ------
    CaseError
        (a ``ValueError``) naming ``road.profile.x`` or ``road.profile.elevation``.
    """
    try:
        xs = np.array(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CaseError("road.profile.x", f"must be a list of numbers (m): {exc}") from None
    try:
        zs = np.array(elevation, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CaseError("road.profile.elevation", f"must be a list of numbers (m): {exc}") from None
    if xs.ndim != 1:
        raise CaseError("road.profile.x", f"must be a 1-D list of positions, got shape {xs.shape}")
    if xs.size < 2:
        raise CaseError("road.profile.x", f"needs at least 2 points, got {xs.size}")
    if zs.ndim != 1 or zs.size != xs.size:
        raise CaseError("road.profile.elevation",
                        f"must have the same length as road.profile.x ({xs.size}), "
                        f"got shape {zs.shape}")
    if not np.all(np.isfinite(xs)):
        raise CaseError("road.profile.x", "must contain only finite values")
    if not np.all(np.isfinite(zs)):
        raise CaseError("road.profile.elevation", "must contain only finite values")
    steps = np.diff(xs)
    if np.any(steps <= 0.0):
        i = int(np.argmax(steps <= 0.0))
        raise CaseError("road.profile.x", f"must be strictly increasing; x[{i + 1}] = {xs[i + 1]} "
                                          f"m follows x[{i}] = {xs[i]} m")
    xs.flags.writeable = False
    zs.flags.writeable = False
    return SampledProfile(xs, zs)
