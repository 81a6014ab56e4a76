"""A continuous record: every channel on one uniform clock, and the detector hits seen meanwhile.

Channels are named ``STATION.CHANNEL`` as in the measurements CSV (``S3.strain``,
``A1.acceleration``; deflection m down +, strain tension +, acceleration m/s² down +, SI units).
Hits name only where and when: the lane (index into the installation's lanes, from 0), the
detector's position along the road ``x`` (m) and the time (s, on the record's clock). They carry
no vehicle or axle label: assigning them is part of weighing (:mod:`core.wim.axles`).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..errors import CaseError

#: dtype of the hits table: lane index, detector position (m), time (s).
HIT_DTYPE = np.dtype([("lane", np.int64), ("x_m", np.float64), ("t_s", np.float64)])


def hits_array(lanes, xs, ts) -> np.ndarray:
    """A hits table (:data:`HIT_DTYPE`) sorted by time, from three equal-length sequences."""
    lanes, xs, ts = np.asarray(lanes, dtype=np.int64), np.asarray(xs, float), np.asarray(ts, float)
    if not (lanes.shape == xs.shape == ts.shape) or lanes.ndim != 1:
        raise CaseError("hits", "lane, x and time must be equal-length 1-D sequences")
    out = np.empty(lanes.size, dtype=HIT_DTYPE)
    out["lane"], out["x_m"], out["t_s"] = lanes, xs, ts
    return out[np.argsort(out["t_s"], kind="stable")]


@dataclass(frozen=True)
class StreamRecord:
    """Channels sampled every ``dt_s`` from ``t0_s``, and unlabelled detector hits.

    Attributes
    ----------
    t0_s : float
        Time of the first sample (s, the record's clock).
    dt_s : float
        Sampling step (s).
    channels : mapping of str → ndarray (n,)
        ``STATION.CHANNEL`` → samples in SI units (float64), all of one length.
    hits : ndarray of :data:`HIT_DTYPE`
        Detector hits, sorted by time (empty when the installation has no detector).
    """

    t0_s: float
    dt_s: float
    channels: Mapping[str, np.ndarray]
    hits: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=HIT_DTYPE))

    def __post_init__(self):
        lengths = {np.asarray(v).shape for v in self.channels.values()}
        if len(lengths) > 1:
            raise CaseError("measurements", f"channels of one record must have one length, got {sorted(lengths)}")
        if not (np.isfinite(self.dt_s) and self.dt_s > 0):
            raise CaseError("measurements", f"the sampling step must be positive, got {self.dt_s!r}")

    @property
    def n_samples(self) -> int:
        return 0 if not self.channels else int(np.asarray(next(iter(self.channels.values()))).size)

    @property
    def duration_s(self) -> float:
        return self.n_samples * self.dt_s

    def time_s(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Sample times (s) of samples ``start..stop`` (default all)."""
        stop = self.n_samples if stop is None else stop
        return self.t0_s + self.dt_s * np.arange(start, stop)

    def index(self, t_s: float) -> int:
        """Index of the sample nearest ``t_s`` (clipped to the record)."""
        return int(np.clip(round((t_s - self.t0_s) / self.dt_s), 0, max(self.n_samples - 1, 0)))

    def window(self, t_start_s: float, t_end_s: float) -> StreamRecord:
        """The samples with ``t_start_s ≤ t < t_end_s`` and the hits in that interval (views, no copy)."""
        i0 = max(0, int(np.ceil((t_start_s - self.t0_s) / self.dt_s - 1e-9)))
        i1 = min(self.n_samples, max(i0, int(np.ceil((t_end_s - self.t0_s) / self.dt_s - 1e-9))))
        hits = self.hits[(self.hits["t_s"] >= t_start_s) & (self.hits["t_s"] < t_end_s)]
        return StreamRecord(t0_s=self.t0_s + i0 * self.dt_s, dt_s=self.dt_s,
                            channels={k: np.asarray(v)[i0:i1] for k, v in self.channels.items()}, hits=hits)
