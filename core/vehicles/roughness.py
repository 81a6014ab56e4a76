"""Road surface profiles: random roughness (ISO 8608 style) and user-given profiles.

Conventions
-----------
* ``x`` is the global longitudinal road coordinate (m); the bridge spans ``0..L`` and negative
  ``x`` is the approach.
* The elevation ``r(x)`` is in metres, **upward positive**; the slope ``dr/dx`` is dimensionless.
* Spatial frequencies ``n`` are in cycle/m. Power spectral densities are **one-sided** in
  cycle/m, in m³/cycle (i.e. m²/(cycle/m)), as in ISO 8608.

Random profile model
--------------------
A zero-mean stationary Gaussian profile with the displacement PSD

    Φ(n) = Φ(n0) · (n / n0)^(−2),   n_min ≤ n ≤ n_max,   n0 = 1/(2π) cycle/m,

realised as a harmonic superposition with independent uniform phases ``θ_k ~ U(0, 2π)``:

    r(x) = Σ_k A_k · cos(2π n_k x + θ_k).

Its variance is ``σ² = ∫ Φ dn = Φ(n0) · n0² · (1/n_min − 1/n_max)`` (:func:`theoretical_variance`).

Design (what :func:`generate_profile` does, and why)
----------------------------------------------------
1. **Frequency grid.** The band is cut into bins ``[j·Δn, (j+1)·Δn]`` of a grid anchored at
   ``n = 0`` (``Δn`` = :attr:`RoughnessSpec.delta_n`, default ``n_min / 10``), clipped to
   ``[n_min, n_max]``. Harmonic ``k`` sits at the bin centre ``n_k = (j + ½)·Δn`` (the
   ``n_min + (k − ½)Δn`` of the textbook method when ``n_min`` is a multiple of ``Δn``) and
   carries the **exact** power of its bin, ``A_k²/2 = ∫_bin Φ dn = Φ(n0) n0² (1/a − 1/b)``,
   instead of the midpoint value ``Φ(n_k)·Δn``. The discrete variance ``Σ A_k²/2`` therefore
   equals the closed form exactly, whatever ``Δn``; the midpoint rule would under-estimate the
   steep ``n^-2`` spectrum near ``n_min`` (by 0.23 % of the first bin's power for ``Δn = n_min/10``).
   Phases come from ``numpy.random.default_rng(seed).uniform(0, 2π, N)``, lowest frequency first.

2. **Exact values on a global grid by one FFT.** Because every ``n_k`` is an odd multiple of
   ``Δn/2``, the profile is anti-periodic, ``r(x + 1/Δn) = −r(x)`` (period ``2/Δn``, 2 km by
   default). On the global nodes ``x_m = m·h`` with ``h = 1/(M·Δn)``,

       r(x_m) + i·r'(x_m) = exp(iπ m/M) · Σ_{q=0}^{M−1} F_q · exp(2πi q m/M),

   where ``F`` holds ``½(C_k + i·D_k)`` at bin ``j`` and ``½(C̄_k + i·D̄_k)`` at bin ``M−1−j``,
   with ``C_k = A_k e^{iθ_k}`` and ``D_k = 2πi n_k C_k`` (the slope's coefficients). So a single
   complex inverse FFT of length ``M`` gives the **exact series value and exact series slope** at
   every node (to round-off, ~1e-17 m). ``M`` is the smallest FFT-friendly length giving
   ``h ≤`` :attr:`RoughnessSpec.grid_step` (default ``0.15 / n_max`` = 0.05 m, i.e. ≈ 6.7 nodes per
   shortest wavelength); with the defaults ``M = 20 000``, ``N = 2 990`` harmonics.
   The FFT is cached per spec (a small LRU cache), so further windows of the same road are free.

3. **Cubic Hermite interpolation between nodes** using the exact node values and node slopes.
   ``slope(x)`` is the exact derivative of that interpolant, so elevation and slope are
   consistent (C¹, and the slope integrates to the elevation). Because the node grid is global
   (anchored at ``x = 0``) and the interpolation is local, the elevation at a given ``x`` is
   bit-for-bit independent of the interval asked for (moving a vehicle's start position does not
   change the road under it). Interpolation error against the exact series, defaults, "average"
   road (σ_r ≈ 7.1 mm, σ_r' ≈ 7.7e-3), 2 000 random points: elevation RMS ≈ 3e-5 σ_r
   (≈ 2e-7 m), max ≈ 1.4e-4 σ_r; slope RMS ≈ 0.17 % σ_r', max ≈ 0.65 % σ_r'. The error scales
   as ``h⁴`` (elevation) and ``h³`` (slope); halving ``grid_step`` divides it by ~16 and ~8
   (at twice the FFT cost). The tests check both.

Cost (development machine, 2 cores, one BLAS/FFT thread, defaults; a **fresh seed every call**,
25 m window, elevation and slope each evaluated at 2 500 points): median ≈ 0.6 ms (0.6–0.85 ms
depending on load). About 0.2 ms is the length-20 000 FFT, 0.1 ms the phases (RNG, cos, sin),
0.05 ms the window's node coefficients and 0.05 ms each 2 500-point evaluation
(:meth:`RoadProfile.evaluate` gives both at once, a little cheaper). With the FFT cached (same
spec again, e.g. another window of the same road) the whole call is ≈ 0.1 ms. For comparison,
a direct sum of 2 990 cosines at 2 × 2 500 points is ~15 M cosines (tens of ms). The FFT cost
grows as ``M log M`` with ``M ≈ 1/(Δn·h)`` and does not depend on the window length; windows
longer than ``1/Δn`` repeat the profile (with a sign flip), which is logged as a warning.

User profiles (:func:`profile_from_samples`) are linearly interpolated, with the piecewise
constant slope of the interpolant. :func:`smooth_profile` is zero everywhere.
"""
from __future__ import annotations

import dataclasses
import functools
import logging
import math
import numbers
from dataclasses import dataclass

import numpy as np


logger = logging.getLogger(__name__)

#: Reference spatial frequency of the roughness coefficient (cycle/m).
N0 = 1.0 / (2.0 * math.pi)
#: Reference spatial frequency of ISO 8608 (cycle/m).
N0_ISO = 0.1

#: Default band (cycle/m).
DEFAULT_N_MIN = 0.01
DEFAULT_N_MAX = 3.0

#: Named surfaces: Φ(n0) at n0 = 1/(2π), m³/cycle.
NAMED_SURFACES = {"good": 5e-6, "average": 20e-6, "poor": 80e-6}
#: ISO 8608 classes: geometric-mean Gd(n0') at n0' = 0.1 cycle/m, m³/cycle.
ISO_CLASSES = {
    "A": 16e-6, "B": 64e-6, "C": 256e-6, "D": 1024e-6,
    "E": 4096e-6, "F": 16384e-6, "G": 65536e-6, "H": 262144e-6,
}

_ACCEPTED = ('"smooth", an ISO 8608 class "A".."H", "good", "average", "poor", or a '
             "non-negative number (m³/cycle at n0 = 1/(2π) cycle/m)")


# --------------------------------------------------------------------------------------------
# Roughness coefficient and spectrum
# --------------------------------------------------------------------------------------------
def roughness_coefficient(roughness) -> float:
    """Roughness coefficient Φ(n0) at n0 = 1/(2π) cycle/m.

    Parameters
    ----------
    roughness : str or float
        ``"smooth"`` (no roughness, 0); an ISO 8608 class ``"A"``..``"H"`` (geometric class mean,
        converted from n0' = 0.1 cycle/m with ``Gd(n0) = Gd(n0')·(n0'/n0)²``); a named surface
        ``"good"`` (5e-6), ``"average"`` (20e-6), ``"poor"`` (80e-6); or a non-negative number
        taken as Φ(n0) in m³/cycle. Labels are case-insensitive.

    Returns
    -------
    float
        Φ(n0) in m³/cycle (one-sided PSD in cycle/m) at n0 = 1/(2π) cycle/m.

    Raises
    ------
    ValueError
        For an unknown label, a negative or non-finite number, or another type; the message lists
        the accepted values.
    """
    if isinstance(roughness, str):
        label = roughness.strip()
        if label.lower() == "smooth":
            return 0.0
        if label.lower() in NAMED_SURFACES:
            return NAMED_SURFACES[label.lower()]
        if label.upper() in ISO_CLASSES:
            return ISO_CLASSES[label.upper()] * (N0_ISO / N0) ** 2
        raise ValueError(f"unknown road roughness {roughness!r}; expected {_ACCEPTED}")
    if isinstance(roughness, numbers.Real) and not isinstance(roughness, bool):
        value = float(roughness)
        if not math.isfinite(value) or value < 0.0:
            raise ValueError(f"road roughness must be finite and >= 0, got {roughness!r}; "
                             f"expected {_ACCEPTED}")
        return value
    raise ValueError(f"road roughness of type {type(roughness).__name__} is not understood; "
                     f"expected {_ACCEPTED}")


def psd(n, phi0: float, n_min: float = DEFAULT_N_MIN, n_max: float = DEFAULT_N_MAX) -> np.ndarray:
    """One-sided displacement PSD Φ(n) = Φ(n0)·(n/n0)^-2 inside the band, 0 outside (m³/cycle).

    Parameters
    ----------
    n : array_like
        Spatial frequency (cycle/m).
    phi0 : float
        Φ(n0) at n0 = 1/(2π) cycle/m (m³/cycle).
    n_min, n_max : float
        Band limits (cycle/m).
    """
    n = np.asarray(n, dtype=float)
    inside = (n >= n_min) & (n <= n_max)
    with np.errstate(divide="ignore"):
        return np.where(inside, phi0 * (N0 / np.where(inside, n, 1.0)) ** 2, 0.0)


def theoretical_variance(phi0: float, n_min: float = DEFAULT_N_MIN,
                         n_max: float = DEFAULT_N_MAX) -> float:
    """Variance of the band-limited profile, σ² = Φ(n0)·n0²·(1/n_min − 1/n_max) (m²).

    Parameters
    ----------
    phi0 : float
        Φ(n0) at n0 = 1/(2π) cycle/m (m³/cycle).
    n_min, n_max : float
        Band limits (cycle/m), ``0 < n_min < n_max``.
    """
    return float(phi0) * N0 ** 2 * (1.0 / n_min - 1.0 / n_max)


def _positive_finite(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return value


@dataclass(frozen=True)
class RoughnessSpec:
    """Parameters of a random road profile.

    Parameters
    ----------
    phi0_m3 : float
        Φ(n0) at n0 = 1/(2π) cycle/m (m³/cycle, one-sided in cycle/m); 0 means a smooth road.
        See :func:`roughness_coefficient` for labels.
    n_min, n_max : float
        Band limits (cycle/m), ``0 < n_min < n_max``. Defaults 0.01 and 3.
    seed : int or None
        Seed of ``numpy.random.default_rng`` for the phases. ``None`` picks a fresh seed at
        construction and records it here, so the profile can be reproduced.
    delta_n : float or None
        Spectral resolution Δn (cycle/m): width of a frequency bin, one harmonic per bin. ``None``
        → ``n_min / 10``. The profile repeats (with a sign flip) every ``1/Δn`` metres.
    grid_step : float or None
        Upper bound on the interpolation node spacing h (m). ``None`` → ``0.15 / n_max``
        (0.05 m for the default band). The actual spacing is :attr:`node_spacing`.
    independent_tracks : bool
        False (default): the same profile under every wheel path. True: each lateral wheel path
        gets its own, independent profile (same spectrum), from :meth:`for_track`.

    Raises
    ------
    ValueError
        For a negative roughness, a bad band (``n_min >= n_max`` or a non-positive limit), a bad
        seed or non-positive resolutions.
    """

    phi0_m3: float
    n_min: float = DEFAULT_N_MIN
    n_max: float = DEFAULT_N_MAX
    seed: int | None = None
    delta_n: float | None = None
    grid_step: float | None = None
    independent_tracks: bool = False

    def __post_init__(self):
        phi0 = self.phi0_m3
        if isinstance(phi0, bool) or not isinstance(phi0, numbers.Real) \
                or not math.isfinite(float(phi0)) or float(phi0) < 0.0:
            raise ValueError(f"phi0_m3 must be a finite number >= 0 (m³/cycle), got {phi0!r}")
        object.__setattr__(self, "phi0_m3", float(phi0))
        n_min = _positive_finite("n_min (cycle/m)", self.n_min)
        n_max = _positive_finite("n_max (cycle/m)", self.n_max)
        if not n_min < n_max:
            raise ValueError(f"n_min must be < n_max, got n_min={n_min} and n_max={n_max} cycle/m")
        object.__setattr__(self, "n_min", n_min)
        object.__setattr__(self, "n_max", n_max)

        delta_n = n_min / 10.0 if self.delta_n is None else _positive_finite(
            "delta_n (cycle/m)", self.delta_n)
        if delta_n > n_max - n_min:
            raise ValueError(f"delta_n ({delta_n} cycle/m) must not exceed the band width "
                             f"n_max - n_min ({n_max - n_min} cycle/m)")
        object.__setattr__(self, "delta_n", delta_n)
        grid_step = 0.15 / n_max if self.grid_step is None else _positive_finite(
            "grid_step (m)", self.grid_step)
        object.__setattr__(self, "grid_step", grid_step)

        seed = self.seed
        if seed is None:
            seed = int(np.random.SeedSequence().entropy)
            logger.info("road roughness: no seed given, picked seed=%d", seed)
        elif isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer or None, got {seed!r}")
        object.__setattr__(self, "seed", int(seed))

    def for_track(self, y_m: float) -> "RoughnessSpec":
        """The spec of the wheel path at lateral position ``y_m`` (m).

        With ``independent_tracks`` the seed is derived from this spec's seed and the path's
        position (to the millimetre), so a given path always sees the same road whatever other
        vehicles are on the deck; otherwise this spec itself.
        """
        if not self.independent_tracks:
            return self
        seed = int(np.random.SeedSequence([self.seed, int(round(float(y_m) * 1000.0)) + 2**31])
                   .generate_state(1)[0])
        return dataclasses.replace(self, seed=seed, independent_tracks=False)

    @classmethod
    def from_roughness(cls, roughness, **kwargs) -> "RoughnessSpec":
        """Build a spec from a label or number accepted by :func:`roughness_coefficient`."""
        return cls(roughness_coefficient(roughness), **kwargs)

    @property
    def is_smooth(self) -> bool:
        """True when the roughness coefficient is zero."""
        return self.phi0_m3 == 0.0

    @property
    def variance(self) -> float:
        """Closed-form variance σ² (m²); the discrete harmonic set matches it exactly."""
        return theoretical_variance(self.phi0_m3, self.n_min, self.n_max)

    @property
    def _bins(self) -> tuple[int, int]:
        """First bin index and number of bins of the Δn grid overlapping the band."""
        j0 = int(math.floor(self.n_min / self.delta_n + 1e-9))
        j1 = int(math.ceil(self.n_max / self.delta_n - 1e-9))
        return j0, j1 - j0

    @property
    def n_harmonics(self) -> int:
        """Number of harmonics N."""
        return self._bins[1]

    @property
    def fft_length(self) -> int:
        """Length M of the FFT that gives the node values."""
        j0, count = self._bins
        need = max(math.ceil(1.0 / (self.delta_n * self.grid_step) - 1e-9), 2 * (j0 + count) + 2)
        return _next_fast_len(need)

    @property
    def node_spacing(self) -> float:
        """Interpolation node spacing h = 1/(M·Δn) (m), ≤ :attr:`grid_step` (to rounding)."""
        return 1.0 / (self.fft_length * self.delta_n)

    @property
    def repeat_length(self) -> float:
        """Length 1/Δn (m) after which the profile repeats with opposite sign."""
        return 1.0 / self.delta_n


@dataclass(frozen=True)
class Harmonics:
    """The discrete harmonic set of a :class:`RoughnessSpec`.

    Attributes
    ----------
    frequencies : ndarray, shape (N,)
        n_k (cycle/m), ascending.
    amplitudes : ndarray, shape (N,)
        A_k (m), with A_k²/2 the exact PSD integral over bin k.
    phases : ndarray, shape (N,)
        θ_k (rad).
    """

    frequencies: np.ndarray
    amplitudes: np.ndarray
    phases: np.ndarray

    @property
    def variance(self) -> float:
        """Σ A_k²/2 (m²), the variance of the realisation over a long window."""
        return float(0.5 * np.sum(self.amplitudes ** 2))


def harmonics(spec: RoughnessSpec) -> Harmonics:
    """Frequencies, amplitudes and phases of the harmonic superposition of ``spec``.

    Parameters
    ----------
    spec : RoughnessSpec

    Returns
    -------
    Harmonics
    """
    j0, count = spec._bins
    j = np.arange(j0, j0 + count, dtype=float)
    lo = np.maximum(j * spec.delta_n, spec.n_min)
    hi = np.minimum((j + 1.0) * spec.delta_n, spec.n_max)
    power = spec.phi0_m3 * N0 ** 2 * (1.0 / lo - 1.0 / hi)
    amplitudes = np.sqrt(2.0 * power)
    phases = np.random.default_rng(spec.seed).uniform(0.0, 2.0 * math.pi, count)
    return Harmonics((j + 0.5) * spec.delta_n, amplitudes, phases)


def series_elevation(spec: RoughnessSpec, x, derivative: int = 0) -> np.ndarray:
    """Direct (slow, O(N·len(x))) sum of the harmonic series, for verification.

    Parameters
    ----------
    spec : RoughnessSpec
    x : array_like
        Positions (m).
    derivative : {0, 1}
        0 for the elevation r (m), 1 for the slope dr/dx (dimensionless).

    Returns
    -------
    ndarray, same shape as ``x``
    """
    h = harmonics(spec)
    x = np.asarray(x, dtype=float)
    flat = x.ravel()
    out = np.empty(flat.size)
    k = 2.0 * math.pi * h.frequencies
    step = max(1, 2_000_000 // max(1, h.frequencies.size))
    for start in range(0, flat.size, step):
        phase = np.multiply.outer(flat[start:start + step], k) + h.phases
        if derivative == 0:
            out[start:start + step] = np.cos(phase) @ h.amplitudes
        elif derivative == 1:
            out[start:start + step] = np.sin(phase) @ (-k * h.amplitudes)
        else:
            raise ValueError(f"derivative must be 0 or 1, got {derivative!r}")
    return out.reshape(x.shape)


@functools.lru_cache(maxsize=64)
def _next_fast_len(n: int) -> int:
    """Smallest 2^a·3^b·5^c·7^d·11^e ≥ n: the lengths pocketfft transforms fastest (what
    ``scipy.fft.next_fast_len`` returns for a complex transform)."""
    if n <= 12:
        return max(int(n), 1)
    best = 2 * n  # a power of two below 2n always qualifies
    p11 = 1
    while p11 < best:
        p7 = p11
        while p7 < best:
            p5 = p7
            while p5 < best:
                p3 = p5
                while p3 < best:
                    x = p3
                    while x < n:
                        x *= 2
                    if x == n:
                        return n
                    best = min(best, x)
                    p3 *= 3
                p5 *= 5
            p7 *= 7
        p11 *= 11
    return best


@functools.lru_cache(maxsize=8)
def _node_transform(spec: RoughnessSpec) -> np.ndarray:
    """Period of q_m with r(x_m) + i r'(x_m) = exp(iπ m/M)·q_(m mod M); read-only, length M."""
    h = harmonics(spec)
    M = spec.fft_length
    j0, count = spec._bins
    j = np.arange(j0, j0 + count)
    c = np.empty(count, dtype=complex)          # C_k = A_k e^{iθ_k} (cos/sin: faster than cexp)
    c.real = h.amplitudes * np.cos(h.phases)
    c.imag = h.amplitudes * np.sin(h.phases)
    # With D_k = 2πi n_k C_k:  ½(C + iD) = ½C(1 − 2πn)  and  ½(C̄ + iD̄) = ½C̄(1 + 2πn).
    two_pi_n = (2.0 * math.pi) * h.frequencies
    spectrum = np.zeros(M, dtype=complex)
    spectrum[j] = c * (0.5 * (1.0 - two_pi_n))
    spectrum[M - 1 - j] = np.conj(c) * (0.5 * (1.0 + two_pi_n))
    # numpy's FFT (the same pocketfft as scipy.fft, bitwise): importing scipy.fft costs a command
    # line run more than its whole simulation.
    q = np.fft.ifft(spectrum, norm="forward")
    q.flags.writeable = False
    return q


