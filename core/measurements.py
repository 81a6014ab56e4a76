"""Measured records as CSV, and identification from them (what a field installation does).

Format (``docs/measurements-format.md``): comment lines start with ``#``; the first other line is
the header, ``time`` (s) then one column per channel named ``STATION.CHANNEL`` with an optional
unit in brackets, e.g. ``S5.deflection [m]``. Channels: ``deflection`` (m, downward positive),
``strain`` (bottom fibre, tension positive, dimensionless), ``acceleration`` (m/s², downward
positive). The time step must be uniform (the whole-crossing method differences in time).
"""
from __future__ import annotations

import csv
import io
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import CaseError
from .identification import AxlePath, IdentificationSettings, Measurements, identify
from .results import SimulationResult

CHANNELS = {"deflection": "m", "strain": "-", "acceleration": "m/s2"}
_HEADER = re.compile(r"^\s*([^.\[\]]+)\.(deflection|strain|acceleration)\s*(\[[^\]]*\])?\s*$")


@dataclass(frozen=True)
class Records:
    """Measured channels on one time axis: ``channels[(station, channel)]`` → (n_t,)."""

    time_s: np.ndarray
    channels: Mapping[tuple[str, str], np.ndarray]

    def measurements(self, settings: IdentificationSettings) -> Measurements:
        """The channels an identification needs, checked to exist."""
        responses = {}
        for name in settings.stations:
            key = (name, settings.response)
            if key not in self.channels:
                raise CaseError("measurements", f"no column {name}.{settings.response} for station {name!r}")
            responses[name] = self.channels[key]
        accelerations = {}
        for name in settings.accelerometers:
            key = (name, "acceleration")
            if key not in self.channels:
                raise CaseError("measurements", f"no column {name}.acceleration for accelerometer {name!r}")
            accelerations[name] = self.channels[key]
        return Measurements(time_s=self.time_s, responses=responses, accelerations=accelerations)


def read_records(source: str | Path | io.TextIOBase) -> Records:
    """Read a measurements CSV (path or open text file); errors name the column or row."""
    if isinstance(source, (str, Path)):
        try:
            text = Path(source).read_text()
        except OSError as exc:
            raise CaseError("measurements", f"cannot read {source}: {exc.strerror}") from None
    else:
        text = source.read()
    rows = [r for r in csv.reader(line for line in text.splitlines() if line.strip() and not line.startswith("#"))]
    if len(rows) < 4:
        raise CaseError("measurements", "needs a header and at least 3 rows of data")
    header = [h.strip().lstrip("\ufeff") for h in rows[0]]
    if not header or header[0].split("[")[0].strip() != "time":
        raise CaseError("measurements", "the first column must be 'time' (s)")
    keys = []
    for h in header[1:]:
        m = _HEADER.match(h)
        if not m:
            raise CaseError("measurements", f"column {h!r}: expected STATION.deflection, STATION.strain or "
                            "STATION.acceleration (optional unit in brackets)")
        keys.append((m.group(1).strip(), m.group(2)))
    if len(set(keys)) != len(keys):
        raise CaseError("measurements", "duplicate column")
    data = np.empty((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise CaseError("measurements", f"row {i}: {len(row)} values, the header has {len(header)}")
        try:
            data[i - 2] = [float(v) for v in row]
        except ValueError:
            raise CaseError("measurements", f"row {i}: not a number") from None
    if not np.all(np.isfinite(data)):
        raise CaseError("measurements", "values must be finite numbers")
    time = data[:, 0]
    dt = np.diff(time)
    if np.any(dt <= 0):
        raise CaseError("measurements", "time must increase strictly")
    if np.max(np.abs(dt - dt.mean())) > 1e-6 * dt.mean() + 1e-9:
        raise CaseError("measurements", "the time step must be uniform")
    return Records(time_s=time, channels={k: data[:, j + 1] for j, k in enumerate(keys)})


def write_records(records: Records, path: str | Path) -> Path:
    """Write a measurements CSV atomically (full precision)."""
    from .bridge.imported import atomic_write

    def write(fh):  # a binary file handle
        keys = list(records.channels)
        lines = ["# axleload measurements/1: time in s; deflection m (down +), strain (tension +), "
                 "acceleration m/s2 (down +)",
                 ",".join(["time [s]"] + [f"{s}.{c} [{CHANNELS[c]}]" for s, c in keys])]
        cols = [records.time_s] + [records.channels[k] for k in keys]
        lines += [",".join(repr(float(v)) for v in row) for row in zip(*cols)]
        fh.write(("\n".join(lines) + "\n").encode())

    return atomic_write(path, write)


def records_from_simulation(result: SimulationResult, settings: IdentificationSettings) -> Records:
    """What the sensors of a simulated run would have recorded, noise included (seeded)."""
    from .identification import measurements_from_simulation

    meas = measurements_from_simulation(result, settings)
    channels = {(n, settings.response): v for n, v in meas.responses.items()}
    channels.update({(n, "acceleration"): v for n, v in meas.accelerations.items()})
    return Records(time_s=result.time_s, channels=channels)


def paths_from_vehicles(vehicles: Sequence, time_s: np.ndarray) -> list[AxlePath]:
    """Axle paths from what a B-WIM site knows: each vehicle's speed, lane, entry and spacings."""
    paths = []
    for iv, veh in enumerate(vehicles):
        offsets = veh.linear_model().axle_offsets_m
        if veh.track_m:
            wheels = (veh.lateral_position_m - veh.track_m / 2, veh.lateral_position_m + veh.track_m / 2)
        else:
            wheels = (veh.lateral_position_m,)
        front = veh.front_position_m(time_s)
        for a, off in enumerate(offsets):
            paths.append(AxlePath(vehicle=iv, axle=a, position_x_m=front - off, wheel_y_m=wheels))
    return paths


def identify_records(bridge, stations, vehicles, records: Records, settings: IdentificationSettings):
    """Identify the axle loads from measured records; returns (IdentificationResult, paths)."""
    if settings.inertia == "full":
        raise CaseError("identification.inertia", "'full' needs the whole bridge's accelerations, which measured "
                        "data does not have; use 'sensors' with accelerometer columns, or 'none'")
    paths = paths_from_vehicles(vehicles, records.time_s)
    return identify(bridge, stations, records.measurements(settings), paths, settings), paths


def measured_result_dict(bridge, records: Records, ident, paths, vehicles) -> dict:
    """Result JSON (schema ``axleload.result/1``) for an identification from measured data."""
    from .results import RESULT_SCHEMA, identification_summary

    axles = [{"vehicle": p.vehicle, "axle": p.axle, "position_x": p.position_x_m.tolist(),
              "lateral_position": float(vehicles[p.vehicle].lateral_position_m)} for p in paths]
    stations: dict = {}
    for (name, channel), values in records.channels.items():
        stations.setdefault(name, {})[channel] = values.tolist()
    out = {"schema": RESULT_SCHEMA, "time": records.time_s.tolist(),
           "modes": {"frequencies_hz": np.asarray(bridge.frequencies_hz).tolist()}, "axles": axles,
           "stations": stations}
    out["identification"] = identification_summary(ident, None, bridge.length_m, axles)
    return out

