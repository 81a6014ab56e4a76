"""Offsets and drift of a continuous record: a baseline tracked between events.

A strain gauge's zero is arbitrary (a constant offset per channel) and moves slowly with
temperature (a drift of a few µε per hour). A high-pass filter would remove both, and with them
part of every vehicle's static response: the response of a crossing is one-signed and lasts about
a second, so any filter slow enough to leave it alone cannot follow drift, and one fast enough
takes a share of its area (the static weight). The baseline is therefore **measured where the
bridge is quiet and interpolated under the events**:

1. a first guess: each channel's densest level over blocks of :data:`COARSE_BLOCK_S` (the middle
   of the shortest interval holding a quarter of the block's samples, the "shorth"), interpolated:
   quiet samples crowd within the noise of the baseline, a vehicle's response spreads over its
   range, so this holds while the bridge is quiet for a quarter of each block;
2. the activity: the sum of the activity channels (the weigh stations) minus their baselines,
   averaged over :data:`SMOOTH_S`; where it exceeds :data:`THRESHOLD_SIGMA` times its noise level
   (σ, robust, from second differences: :func:`noise_level`), the record is active (vehicles, and
   the bridge's free vibration after them); gaps shorter than :data:`HOLD_S` are closed and
   :data:`MARGIN_S` added either side;
3. each channel's baseline: the median of the quiet samples of each block of :data:`BLOCK_S` (at
   least a quarter of it quiet), placed at their mean time, linearly interpolated between blocks
   and under the events, constant before the first and after the last;
4. steps 2–3 again with that baseline.

The baseline under an event is thus a straight line between the quiet stretches on either side:
exact for offsets, and for drift off by its curvature over a few seconds (a few µε per hour is
~10⁻³ µε per second). The response of the events is left untouched.
"""
from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d

from ..errors import CaseError
from .record import StreamRecord

#: Detection threshold, in noise levels of the smoothed activity signal.
THRESHOLD_SIGMA = 6.0
#: The noise level the threshold assumes is at least this share of the activity signal's peak.
NOISE_FLOOR_SHARE = 1e-3
#: Averaging of the activity signal (s).
SMOOTH_S = 0.02
#: Quiet gaps shorter than this inside activity are active (the zero crossings of a vibration) (s).
HOLD_S = 0.5
#: Margin added either side of the activity before the baseline is measured (s).
MARGIN_S = 0.5
#: Blocks over which the baseline is measured (s), and those of the first guess (s).
BLOCK_S, COARSE_BLOCK_S = 2.0, 10.0
#: Share of a block that must be quiet for it to give a baseline value.
MIN_QUIET_SHARE = 0.25


def noise_level(samples: np.ndarray) -> float:
    """Standard deviation of white noise on ``samples``, robust to the signal: from the median
    absolute deviation of second differences (``Var Δ²e = 6 σ²``). 0 for fewer than 3 samples."""
    x = np.asarray(samples, dtype=float)
    if x.size < 3:
        return 0.0
    d2 = np.diff(x, 2)
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / math.sqrt(6.0))


def channel_names(record: StreamRecord, stations: Sequence[str], kind: str) -> list[str]:
    """The record's channel ``STATION.kind`` of each station; a missing one is refused by name."""
    names = [f"{s}.{kind}" for s in stations]
    for name in names:
        if name not in record.channels:
            raise CaseError("measurements", f"the record has no channel {name!r} (it has "
                            f"{', '.join(sorted(record.channels)) or 'none'})")
    return names


def activity_signal(record: StreamRecord, channels: Sequence[str], baseline: Mapping[str, np.ndarray] | None = None,
                    smooth_s: float = SMOOTH_S) -> tuple[np.ndarray, float]:
    """The sum of ``channels`` (minus their baselines), averaged over ``smooth_s``, and its noise level.

    The noise level is that of the raw sum (:func:`noise_level`) divided by √(averaged samples), as
    for white noise."""
    total = np.zeros(record.n_samples)
    for name in channels:
        total += np.asarray(record.channels[name], dtype=float)
        if baseline is not None:
            total -= baseline[name]
    sigma = noise_level(total)
    width = max(1, int(round(smooth_s / record.dt_s)))
    return uniform_filter1d(total, width, mode="nearest"), sigma / math.sqrt(width)


def active_mask(signal: np.ndarray, sigma: float, dt_s: float, threshold_sigma: float = THRESHOLD_SIGMA,
                hold_s: float = HOLD_S) -> np.ndarray:
    """Samples where ``|signal| > threshold_sigma·σ``, with quiet gaps shorter than ``hold_s`` closed;
    σ is ``sigma`` but at least :data:`NOISE_FLOOR_SHARE` of the signal's peak (a record without
    noise would otherwise never be at rest: free vibration decays, it does not stop)."""
    peak = float(np.max(np.abs(signal), initial=0.0))
    mask = np.abs(signal) > threshold_sigma * max(sigma, NOISE_FLOOR_SHARE * peak, np.finfo(float).tiny)
    return close_gaps(mask, int(round(hold_s / dt_s)))


def close_gaps(mask: np.ndarray, n: int) -> np.ndarray:
    """``mask`` with every run of False shorter than ``n`` samples between two True runs set True."""
    out = mask.copy()
    for i0, i1 in stretches(~mask):
        if 0 < i0 and i1 < mask.size and i1 - i0 < n:
            out[i0:i1] = True
    return out


def dilate(mask: np.ndarray, before: int, after: int) -> np.ndarray:
    """``mask`` widened by ``before`` samples before each True run and ``after`` after it."""
    out = mask.copy()
    for i0, i1 in stretches(mask):
        out[max(0, i0 - before):min(mask.size, i1 + after)] = True
    return out


def stretches(mask: np.ndarray) -> list[tuple[int, int]]:
    """The runs of True in ``mask`` as ``(start, stop)`` sample indices (stop exclusive)."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    edges = np.flatnonzero(m[1:] != m[:-1])
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2])]


def _block_medians(x: np.ndarray, use: np.ndarray, block: int, min_count: int) -> tuple[np.ndarray, np.ndarray]:
    """Median of the used samples of each block and their mean index, for blocks with enough of them."""
    n = x.size
    nb = max(1, -(-n // block))
    vals = np.full(nb * block, np.nan)
    vals[:n] = np.where(use, x, np.nan)
    idx = np.full(nb * block, np.nan)
    idx[:n] = np.where(use, np.arange(n, dtype=float), np.nan)
    vals, idx = vals.reshape(nb, block), idx.reshape(nb, block)
    count = np.sum(np.isfinite(vals), axis=1)
    keep = count >= max(1, min_count)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(idx[keep], axis=1), np.nanmedian(vals[keep], axis=1)


def _block_shorth(x: np.ndarray, block: int, share: float = MIN_QUIET_SHARE) -> tuple[np.ndarray, np.ndarray]:
    """Per block: the middle index and the median of the shortest interval of values holding
    ``share`` of the block's samples (the densest level)."""
    at, value = [], []
    for i0 in range(0, x.size, block):
        v = np.sort(x[i0:i0 + block])
        k = max(1, int(math.ceil(share * v.size)) - 1)
        if v.size <= k:
            j, k = 0, v.size - 1
        else:
            j = int(np.argmin(v[k:] - v[:-k]))
        at.append(i0 + 0.5 * (min(x.size, i0 + block) - 1 - i0))
        value.append(float(np.median(v[j:j + k + 1])))
    return np.array(at), np.array(value)


def _interpolated(x: np.ndarray, use: np.ndarray | None, block: int, min_count: int) -> np.ndarray:
    at, value = _block_shorth(x, block) if use is None else _block_medians(x, use, block, min_count)
    if at.size == 0:  # nothing quiet: the median of everything
        return np.full(x.size, float(np.median(x)) if x.size else 0.0)
    return np.interp(np.arange(x.size, dtype=float), at, value)


@dataclass(frozen=True)
class Baseline:
    """Each channel's baseline (offset plus drift) at every sample of a record.

    Attributes
    ----------
    values : mapping of channel → ndarray (n,)
    quiet : ndarray of bool (n,)
        The samples the baseline was measured on (no activity within the margin).
    noise : mapping of channel → float
        Each channel's noise level (:func:`noise_level`, same units as the channel).
    """

    values: Mapping[str, np.ndarray]
    quiet: np.ndarray
    noise: Mapping[str, float]

    def remove(self, record: StreamRecord) -> StreamRecord:
        """The record with every channel's baseline subtracted (hits unchanged)."""
        return StreamRecord(t0_s=record.t0_s, dt_s=record.dt_s, hits=record.hits,
                            channels={k: np.asarray(v, dtype=float) - self.values[k] for k, v in record.channels.items()})


def track_baseline(record: StreamRecord, activity_channels: Sequence[str], threshold_sigma: float = THRESHOLD_SIGMA,
                   smooth_s: float = SMOOTH_S, hold_s: float = HOLD_S, margin_s: float = MARGIN_S,
                   block_s: float = BLOCK_S, iterations: int = 2) -> Baseline:
    """Offsets and drift of every channel, tracked between events (see the module docstring).

    Parameters
    ----------
    record : StreamRecord
    activity_channels : sequence of str
        The channels whose sum shows the events (the weigh stations' strain or deflection).
    threshold_sigma, smooth_s, hold_s, margin_s, block_s : float
        See the module's constants.
    iterations : int
        Passes of steps 2–3.
    """
    if not activity_channels:
        raise CaseError("weigh_stations", "the baseline needs at least one channel to find the events on")
    dt = record.dt_s
    coarse = max(1, int(round(COARSE_BLOCK_S / dt)))
    block = max(1, int(round(block_s / dt)))
    values = {k: _interpolated(np.asarray(v, dtype=float), None, coarse, 1) for k, v in record.channels.items()}
    margin = int(round(margin_s / dt))
    quiet = np.ones(record.n_samples, dtype=bool)
    for _ in range(max(1, iterations)):
        signal, sigma = activity_signal(record, activity_channels, values, smooth_s)
        quiet = ~dilate(active_mask(signal, sigma, dt, threshold_sigma, hold_s), margin, margin)
        min_count = int(math.ceil(MIN_QUIET_SHARE * block))
        values = {k: _interpolated(np.asarray(v, dtype=float), quiet, block, min_count)
                  for k, v in record.channels.items()}
    noise = {k: noise_level(np.asarray(v, dtype=float)) for k, v in record.channels.items()}
    return Baseline(values=values, quiet=quiet, noise=noise)
