"""The deck's stiffness tracked from its own first frequency, in the free vibration after events.

A deck's first natural frequency follows its stiffness, ``f ∝ √E`` (the mass does not change with
the temperature), so ``E/E_ref = (f/f_ref)²`` with ``f_ref`` the frequency measured when the model
was calibrated. After the last vehicle of an event has left the span the bridge rings down freely
for a while before the window ends; where that tail is long enough (:data:`MIN_TAIL_S`) each
accelerometer's record is band-passed around ``f_ref`` (:data:`BAND`) and fitted with one damped
sinusoid ``e^{−ζωt}(a cos ωt + b sin ωt)``, the frequency the median over the accelerometers. An
event is then weighed with the median of the estimates of its window (the record's windows of
:func:`core.wim.pipeline.weigh_file`, five minutes by default: the temperature moves little within
one), its weights times ``(f/f_ref)²``. No thermometer and no coefficient are needed, only
accelerometers and a reference frequency; a window with no usable tail is weighed as calibrated,
with a warning.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import butter, sosfiltfilt

#: Shortest free-vibration tail used (s, after the last vehicle's exit), and what is cut at each
#: end of it after the band-pass filter (s).
MIN_TAIL_S, EDGE_S = 1.2, 0.2
#: The band-pass filter around the reference frequency (its edges as shares of it) and its order.
BAND, ORDER = (0.7, 1.4), 4
#: A tail is used when its filtered first peak is this many times the fit's RMS misfit.
MIN_SNR = 20.0


def decay_frequency(signal: np.ndarray, dt_s: float, reference_hz: float) -> float | None:
    """The frequency (Hz) of a free decay near ``reference_hz`` in ``signal`` (one channel), or None
    when the tail is too short or too weak (see the module docstring)."""
    x = np.asarray(signal, dtype=float)
    edge = round(EDGE_S / dt_s)
    nyquist = 0.5 / dt_s
    lo, hi = BAND[0] * reference_hz, min(BAND[1] * reference_hz, 0.95 * nyquist)
    if x.size * dt_s < MIN_TAIL_S or not lo < hi:
        return None
    y = sosfiltfilt(butter(ORDER, [lo, hi], btype="band", fs=1.0 / dt_s, output="sos"), x - x.mean())[edge:-edge]
    if y.size < 8:
        return None
    t = np.arange(y.size) * dt_s

    def residual(p):
        a, b, f, z = p
        w = 2.0 * math.pi * f
        return np.exp(-z * w * t) * (a * np.cos(w * t) + b * np.sin(w * t)) - y

    fit = least_squares(residual, [y[0], 0.0, reference_hz, 0.02],
                        bounds=([-np.inf, -np.inf, lo, 0.0], [np.inf, np.inf, hi, 0.3]))
    misfit = float(np.sqrt(np.mean(fit.fun ** 2)))
    peak = float(np.max(np.abs(y[:max(round(1.5 / (reference_hz * dt_s)), 4)])))
    # one damped mode, well above what it leaves unexplained (noise, other modes in the band)
    if not fit.success or peak < MIN_SNR * misfit:
        return None
    return float(fit.x[2])


def event_frequency(record, accelerometers: Sequence[str], tail_start_s: float, reference_hz: float) -> float | None:
    """The first frequency (Hz) in an event window's free vibration from ``tail_start_s`` (record
    clock) to its end: the median over the accelerometers that give one (None if none does)."""
    t0 = float(record.t0_s)
    i0 = max(0, math.ceil((tail_start_s - t0) / record.dt_s))
    found = []
    for name in accelerometers:
        key = f"{name}.acceleration"
        if key in record.channels:
            f = decay_frequency(np.asarray(record.channels[key], dtype=float)[i0:], record.dt_s, reference_hz)
            if f is not None:
                found.append(f)
    return float(np.median(found)) if found else None


def stiffness_factors(estimates: Sequence[float | None], reference_hz: float) -> float | None:
    """``(f/f_ref)²`` of the median of a window's frequency estimates (None where there is none)."""
    values = [f for f in estimates if f is not None]
    if not values:
        return None
    return (float(np.median(values)) / reference_hz) ** 2
