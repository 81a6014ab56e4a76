"""What the dashboard's traffic panel draws of a weighing, beyond ``vehicles.json``: computed on the
``wim`` job's worker and kept with the job, so that a long record stays responsive.

* ``timeline.json`` (:func:`timeline`): the record's response channels (strain, or deflection: every
  station's but the accelerometers') as a min/max envelope per time bucket, at most
  :data:`MAX_BUCKETS` buckets whatever the record's length (two points each per channel), each
  channel less its offset (the median of its bucket means: the bridge is at rest most of the time),
  and the cars counted (when each was at x = 0, its lane);
* ``forces.npz`` (:func:`forces_npz`): each weighed truck's identified time-varying force per axle
  over its event window, decimated to at most :data:`MAX_FORCE_POINTS` samples (float32), read one
  vehicle at a time by :func:`vehicle_forces` (``GET /api/wim/{id}/vehicles/{index}/forces``).
"""
from __future__ import annotations

import io
import json
import math

import numpy as np

#: Most time buckets of the timeline (each gives a minimum and a maximum per channel).
MAX_BUCKETS = 1500
#: Most samples kept of a truck's force histories (per axle).
MAX_FORCE_POINTS = 600
#: Seconds of record read at a time for the timeline.
READ_S = 60.0
_SCALES = {"strain": (1e6, "µε"), "deflection": (1e3, "mm")}


class _Envelope:
    """Min, max, sum and count of samples per bucket of ``width`` samples; the width doubles whenever
    there would be more than :data:`MAX_BUCKETS` buckets, so one pass needs no length known ahead."""

    def __init__(self, n_channels: int, width: int = 1):
        self.width = max(1, int(width))
        self.keys = np.zeros(0, dtype=np.int64)
        self.mn = self.mx = self.sm = np.zeros((0, n_channels))
        self.ct = np.zeros(0, dtype=np.int64)

    def _reduce(self, keys, mn, mx, sm, ct):
        starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
        return (keys[starts], np.minimum.reduceat(mn, starts, axis=0), np.maximum.reduceat(mx, starts, axis=0),
                np.add.reduceat(sm, starts, axis=0), np.add.reduceat(ct, starts))

    def add(self, first: int, data: np.ndarray) -> None:
        if not data.shape[0]:
            return
        keys = (first + np.arange(data.shape[0])) // self.width
        parts = self._reduce(keys, data, data, data, np.ones(data.shape[0], dtype=np.int64))
        self._join(*parts)
        while self.keys.size > MAX_BUCKETS:
            self.width *= 2
            self.keys = self.keys // 2
            self.keys, self.mn, self.mx, self.sm, self.ct = self._reduce(self.keys, self.mn, self.mx, self.sm, self.ct)

    def _join(self, keys, mn, mx, sm, ct):
        cat = lambda a, b: np.concatenate([a, b])  # noqa: E731
        self.keys, self.mn, self.mx, self.sm, self.ct = self._reduce(
            cat(self.keys, keys), cat(self.mn, mn), cat(self.mx, mx), cat(self.sm, sm), cat(self.ct, ct))


def timeline(path, installation, expected_s: float | None = None, cars: list | None = None) -> dict:
    """The timeline of a record file (module docstring); ``expected_s`` (its length, if known) only
    sets the first bucket width."""
    from core import installation_channels, iter_windows

    response = installation.response
    channels = [c for c in installation_channels(installation) if c.endswith(f".{response}")]
    env = t0 = dt = None
    first = 0
    for window in iter_windows(path, READ_S, 0.0, installation):
        if env is None:
            t0, dt = window.t0_s, window.dt_s
            channels = [c for c in channels if c in window.channels]
            width = math.ceil(expected_s / dt / MAX_BUCKETS) if expected_s else 1
            env = _Envelope(len(channels), width)
        data = np.column_stack([window.channels[c] for c in channels]) if channels else np.zeros((window.n_samples, 0))
        env.add(first, data)
        first += window.n_samples
    scale, unit = _SCALES.get(response, (1.0, ""))
    out = {"schema": "axleload.wim_timeline/1", "quantity": response, "unit": unit, "t0_s": t0, "dt_s": dt,
           "duration_s": first * dt if dt else 0.0, "bucket_s": env.width * dt if env else None,
           "t": [], "channels": {}, "cars": cars or [],
           "note": "each channel less its offset (the median of its bucket means); min and max per bucket"}
    if env is None or not env.keys.size:
        return out
    out["t"] = np.round(t0 + env.keys * env.width * dt, 6).tolist()
    means = env.sm / env.ct[:, None]
    for j, name in enumerate(channels):
        offset = float(np.median(means[:, j]))
        out["channels"][name] = {"offset": offset, "min": np.round((env.mn[:, j] - offset) * scale, 4).tolist(),
                                 "max": np.round((env.mx[:, j] - offset) * scale, 4).tolist()}
    return out


def forces_npz(vehicles: list[dict]) -> bytes:
    """Take each vehicle's ``forces_n`` and ``time_s`` (from :func:`core.weigh_file` with
    ``keep_forces``) out of its entry and pack them, decimated, into an NPZ (module docstring)."""
    arrays = {}
    for i, v in enumerate(vehicles):
        forces = np.asarray(v.pop("forces_n", np.zeros((0, 0))), dtype=float)
        time = np.asarray(v.pop("time_s", np.zeros(0)), dtype=float)
        if not time.size:
            continue
        step = max(1, math.ceil(time.size / MAX_FORCE_POINTS))
        arrays[f"t_{i}"] = time[::step]
        arrays[f"f_{i}"] = forces[:, ::step].astype(np.float32)
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def vehicle_forces(path, index: int) -> dict:
    """One vehicle's forces from ``forces.npz``: ``time_s`` and ``forces_n`` (per axle, null off the
    span); KeyError if the file has no such vehicle."""
    with np.load(path) as npz:
        if f"t_{index}" not in npz.files:
            raise KeyError(index)
        time, forces = npz[f"t_{index}"], npz[f"f_{index}"].astype(float)
    rows = [[None if not math.isfinite(x) else round(x, 1) for x in row] for row in forces.tolist()]
    return {"vehicle": index, "time_s": np.round(time, 6).tolist(), "forces_n": rows}


def timeline_bytes(doc: dict) -> bytes:
    return json.dumps(doc, allow_nan=False, separators=(",", ":")).encode()
