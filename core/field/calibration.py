"""Calibration with a known truck: updating the identification model from field measurements.

A truck whose static axle loads and spacings are known (weighed) crosses the bridge; from the
records at the stations this module estimates

* **a global stiffness factor** by least squares: the records, low-passed below the bridge's first
  natural frequency (so the bridge's own vibration is filtered out), are fitted by ``s · R_model``
  with ``R_model`` the model's static response to the known loads on their measured paths; the
  stiffness factor is ``1/s`` (a stiffer bridge deflects less);
* **the static influence line** of each station along the truck's lane, by the matrix method of
  OBrien et al. (1999, as used in B-WIM): with the line piecewise linear between nodes, every
  record sample is a known linear combination of the node ordinates weighted by the axle loads,
  and the ordinates follow from one regularised least-squares problem (a second-difference
  penalty against noise; the ordinates vanish at the supports);
* **the bridge's natural frequencies and damping** from the free vibration after the truck has
  left, by the matrix pencil method (Hua & Sarkar 1990): the free decay is a sum of damped
  exponentials whose poles are the eigenvalues of a pencil of two shifted Hankel matrices.
  Frequencies scale as √(stiffness/mass), so with the stiffness factor they give a mass factor.

All functions here are pure numpy/scipy on arrays; the case-level calibration that simulates or
reads the crossings lives with the identification.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.signal
import scipy.sparse as sp
import scipy.sparse.linalg

log = logging.getLogger(__name__)


def lowpass(records: np.ndarray, dt_s: float, cutoff_hz: float) -> np.ndarray:
    """Zero-phase 4th-order Butterworth low-pass along axis 0 (no-op when the cutoff is above Nyquist)."""
    fs = 1.0 / dt_s
    if cutoff_hz >= 0.45 * fs or records.shape[0] < 30:
        return np.array(records, dtype=float)
    sos = scipy.signal.butter(4, cutoff_hz, fs=fs, output="sos")
    return scipy.signal.sosfiltfilt(sos, records, axis=0)


@dataclass(frozen=True)
class ScaleFit:
    """Least-squares fit ``measured ≈ scale · predicted``.

    Attributes
    ----------
    scale : float
    residual_percent : float
        ``‖measured − scale·predicted‖ / ‖measured‖ × 100``.
    """

    scale: float
    residual_percent: float


def fit_scale(measured: np.ndarray, predicted: np.ndarray) -> ScaleFit:
    """The scale that best maps ``predicted`` onto ``measured`` (least squares over every sample)."""
    m = np.asarray(measured, dtype=float).ravel()
    p = np.asarray(predicted, dtype=float).ravel()
    ok = np.isfinite(m) & np.isfinite(p)
    m, p = m[ok], p[ok]
    denom = float(p @ p)
    if denom <= 0.0:
        raise ValueError("the model predicts no response to the calibration truck at the stations")
    s = float(m @ p) / denom
    res = 100.0 * float(np.linalg.norm(m - s * p) / max(np.linalg.norm(m), 1e-300))
    return ScaleFit(scale=s, residual_percent=res)


def stiffness_factor(measured: np.ndarray, predicted_static: np.ndarray, dt_s: float,
                     first_frequency_hz: float) -> tuple[float, float]:
    """Global stiffness factor of the bridge relative to the model, and the fit's residual (%).

    Parameters
    ----------
    measured : ndarray (n_t, n_s)
        Records of the calibration crossing (deflection m or strain).
    predicted_static : ndarray (n_t, n_s)
        The model's static response to the truck's known static loads on their paths.
    dt_s : float
        Sampling interval (s).
    first_frequency_hz : float
        The model's (or the measured) first natural frequency; both signals are low-passed at
        half of it, where the crossing's quasi-static response lives and the bridge's own
        vibration does not.

    Returns
    -------
    factor : float
        Stiffness of the bridge / stiffness of the model (1/scale).
    residual_percent : float
    """
    cut = 0.5 * first_frequency_hz
    fit = fit_scale(lowpass(np.atleast_2d(measured.T).T, dt_s, cut), lowpass(np.atleast_2d(predicted_static.T).T,
                                                                             dt_s, cut))
    if fit.scale <= 0:
        raise ValueError("the records and the model's response to the calibration truck have opposite signs")
    return 1.0 / fit.scale, fit.residual_percent


def _hat_matrix(x: np.ndarray, nodes: np.ndarray) -> sp.csr_matrix:
    """Linear interpolation weights of the points ``x`` on ``nodes`` (0 outside), (n_points, n_nodes)."""
    x = np.asarray(x, dtype=float).ravel()
    n = nodes.size
    j = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, n - 2)
    w = (x - nodes[j]) / (nodes[j + 1] - nodes[j])
    inside = (x >= nodes[0]) & (x <= nodes[-1])
    rows = np.flatnonzero(inside)
    data = np.concatenate([1.0 - w[inside], w[inside]])
    cols = np.concatenate([j[inside], j[inside] + 1])
    return sp.csr_matrix((data, (np.concatenate([rows, rows]), cols)), shape=(x.size, n))


@dataclass(frozen=True)
class InfluenceLine:
    """A station's static influence line along one lane (from calibration).

    Attributes
    ----------
    x_m : ndarray (n_nodes,)
        Node positions along the span (m), 0 … L.
    values : ndarray (n_nodes,)
        Response per newton of axle load (m/N or 1/N) at each node; linear in between, 0 off the span.
    lane_y_m : float
        The lane's centre line (m) the line was measured on.
    residual_percent : float
        Misfit of the calibration records (%).
    """

    x_m: np.ndarray
    values: np.ndarray
    lane_y_m: float
    residual_percent: float

    def __call__(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        out = np.interp(x, self.x_m, self.values, left=0.0, right=0.0)
        return np.where((x > self.x_m[0]) & (x < self.x_m[-1]), out, 0.0)


def influence_line(record: np.ndarray, axle_x_m: np.ndarray, axle_loads_n: np.ndarray, length_m: float,
                   lane_y_m: float = 0.0, node_spacing_m: float = 0.5, smoothing: float = 1e-2,
                   pinned: bool = True) -> InfluenceLine:
    """Influence line of one station from a crossing of known axle loads (OBrien's matrix method).

    Parameters
    ----------
    record : ndarray (n_t,)
        The station's record (low-pass it first if the bridge vibrates visibly).
    axle_x_m : ndarray (n_t, n_axles)
        Every axle's position at every sample (m), e.g. from the detectors.
    axle_loads_n : ndarray (n_axles,)
        Static axle loads of the calibration truck (N).
    length_m : float
        Span (m).
    node_spacing_m : float
        Spacing of the line's nodes (m).
    smoothing : float
        Weight of the second-difference penalty, relative to the data term's scale (dimensionless).
    pinned : bool
        Ordinates zero at the supports (simply supported span).

    Notes
    -----
    The defaults (0.5 m nodes, smoothing 1e-2) were chosen on a 25 m beam's closed-form midspan
    line with 1 % noise, noise seeds 5 and 6 (max error 0.6 % of the peak; 1.3 % with 0.25 m nodes
    and 1e-4); the test checks seed 4.
    """
    n_el = max(int(round(length_m / node_spacing_m)), 2)
    nodes = np.linspace(0.0, length_m, n_el + 1)
    rec = np.asarray(record, dtype=float)
    X = np.asarray(axle_x_m, dtype=float)
    A = sp.csr_matrix((rec.size, nodes.size))
    for a, p in enumerate(np.asarray(axle_loads_n, dtype=float)):
        A = A + p * _hat_matrix(X[:, a], nodes)
    free = np.arange(1, nodes.size - 1) if pinned else np.arange(nodes.size)
    A = A[:, free].tocsr()
    scale = float(abs(A).max()) or 1.0
    A = A / scale
    m = free.size
    D = sp.diags([np.ones(m - 2), -2 * np.ones(m - 2), np.ones(m - 2)], [0, 1, 2], shape=(m - 2, m))
    lhs = (A.T @ A + smoothing * (A.T @ A).diagonal().mean() * (D.T @ D)).tocsc()
    sol = scipy.sparse.linalg.spsolve(lhs, A.T @ rec)
    values = np.zeros(nodes.size)
    values[free] = sol / scale
    fitted = A @ sol
    res = 100.0 * float(np.linalg.norm(rec - fitted) / max(np.linalg.norm(rec), 1e-300))
    return InfluenceLine(x_m=nodes, values=values, lane_y_m=float(lane_y_m), residual_percent=res)


@dataclass(frozen=True)
class FreeVibration:
    """Modes seen in a free decay: frequencies (Hz, ascending) and damping ratios (−)."""

    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    amplitudes: np.ndarray


def free_vibration_modes(signal: np.ndarray, dt_s: float, n_modes: int = 2, order: int | None = None,
                         max_frequency_hz: float | None = None) -> FreeVibration:
    """Frequencies and damping ratios of the free decay ``signal`` by the matrix pencil method.

    Parameters
    ----------
    signal : ndarray (n_t,) or (n_t, n_channels)
        Free vibration (after the last axle has left), sampled every ``dt_s``. Several channels
        share their poles (stacked Hankel matrices).
    dt_s : float
    n_modes : int
        How many modes to return (the strongest, by amplitude).
    order : int or None
        Model order (number of complex poles kept); default ``4 · n_modes`` (extra poles soak up
        noise and the static offset).
    max_frequency_hz : float or None
        Ignore poles above this frequency.

    Returns
    -------
    FreeVibration
        Sorted by frequency.
    """
    y = np.asarray(signal, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    # Decimate so the decay spans a few hundred samples: the pencil stays small and well conditioned.
    n_t = y.shape[0]
    step = max(1, n_t // 600)
    y = y[::step] - y[::step].mean(axis=0)
    h = dt_s * step
    n = y.shape[0]
    L = n // 3
    order = 4 * n_modes if order is None else order
    Y = np.vstack([scipy.linalg.hankel(y[: n - L, c], y[n - L - 1:, c]) for c in range(y.shape[1])])
    # Rank-`order` projection of the data (noise suppression), then the shift-invariance eigenproblem.
    _, s, Vt = np.linalg.svd(Y, full_matrices=False)
    order = min(order, Vt.shape[0] - 1)
    V = Vt[:order].T  # (L+1, order)
    V1, V2 = V[:-1], V[1:]
    z = np.linalg.eigvals(np.linalg.pinv(V1) @ V2)
    z = z[np.abs(z) > 1e-12]
    s_poles = np.log(z) / h
    wn = np.abs(s_poles)
    fn = wn / (2 * np.pi)
    zeta = -s_poles.real / np.maximum(wn, 1e-300)
    keep = (s_poles.imag > 0) & (zeta > 0) & (zeta < 0.5)
    if max_frequency_hz is not None:
        keep &= fn <= max_frequency_hz
    fn, zeta, z = fn[keep], zeta[keep], z[keep]
    if fn.size == 0:
        return FreeVibration(np.zeros(0), np.zeros(0), np.zeros(0))
    # Amplitudes: least squares of the data on the kept poles (and their conjugates).
    k = np.arange(n)[:, None]
    basis = np.hstack([z[None, :] ** k, np.conj(z)[None, :] ** k])
    coef, *_ = np.linalg.lstsq(basis, y.astype(complex), rcond=None)
    amp = np.linalg.norm(coef[: z.size], axis=1)
    strongest = np.argsort(amp)[::-1][:n_modes]
    order_f = strongest[np.argsort(fn[strongest])]
    return FreeVibration(frequencies_hz=fn[order_f], damping_ratios=zeta[order_f], amplitudes=amp[order_f])


def mass_factor(stiffness: float, frequency_ratio: float) -> float:
    """Mass factor from the stiffness factor and measured/model frequency ratio: f ∝ √(k/m)."""
    if not (frequency_ratio > 0 and math.isfinite(frequency_ratio)):
        raise ValueError(f"frequency ratio must be positive, got {frequency_ratio}")
    return stiffness / frequency_ratio**2
